"""Every shipped config and sweep still gives the results recorded in ``tests/data/shipped_results.json``.

The record is what the command line printed and stored when it was made (its generator,
``tests/data/make_shipped_results.py``, says how to remake it after a change meant to change results).
Final errors agree to the printed digits: within half a unit of the tables' last digit (0.005 deg).
An online controller's (NO's, NMPC's) on a few sweep points is allowed twice its recorded rounding
sensitivity where that is larger: the spread of its final error when the plan changes by rounding alone
(``sensitivity`` in the record), which is what another processor's rounding moves it by.
"""

from __future__ import annotations

import importlib.util
import json

import numpy as np
import pytest

from .conftest import ROOT

DATA = ROOT / "tests" / "data"
PRINTED = 0.005  # deg (m for the cart): half a unit of the tables' two decimals
SENSITIVITY_FACTOR = 2.0  # what a sensitive point may move, in units of its recorded spread
RECORDED = json.loads((DATA / "shipped_results.json").read_text())


def _generator():
    spec = importlib.util.spec_from_file_location("make_shipped_results", DATA / "make_shipped_results.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


GENERATOR = _generator()
pytestmark = [pytest.mark.slow, pytest.mark.long, pytest.mark.reference]


def test_the_record_covers_every_shipped_config_and_sweep():
    assert [c.stem for c in GENERATOR.CONFIGS] == sorted(RECORDED["configs"])
    assert [s.stem for s in GENERATOR.SWEEPS] == sorted(RECORDED["sweeps"])


@pytest.mark.parametrize("config", GENERATOR.CONFIGS, ids=lambda p: p.stem)
def test_shipped_config_gives_the_recorded_results(config, tmp_path):
    rec, now = RECORDED["configs"][config.stem], GENERATOR.config_result(config, tmp_path)
    assert now["u_hat_norm"] == pytest.approx(rec["u_hat_norm"], rel=1e-9)
    assert now["final_errors"].keys() == rec["final_errors"].keys()
    for c, errors in rec["final_errors"].items():
        np.testing.assert_allclose(now["final_errors"][c], errors, rtol=0, atol=PRINTED, err_msg=c)


@pytest.mark.parametrize("sweep", GENERATOR.SWEEPS, ids=lambda p: p.stem)
def test_shipped_sweep_gives_the_recorded_results(sweep, tmp_path):
    rec, now = RECORDED["sweeps"][sweep.stem], GENERATOR.sweep_result(sweep, tmp_path)
    assert now.keys() == rec.keys()
    for c, errors in rec.items():
        errors = np.array(errors, dtype=float)
        tolerance = np.full(len(errors), PRINTED)
        if c in RECORDED["sensitivity"]:
            tolerance = np.maximum(tolerance, SENSITIVITY_FACTOR * np.array(RECORDED["sensitivity"][c][sweep.stem]))
        moved = np.abs(np.array(now[c], dtype=float) - errors)
        assert np.array_equal(np.isnan(moved), np.isnan(errors)), f"{c}: other points diverge"
        beyond = np.flatnonzero(np.nanmax(moved, axis=1, initial=0.0) > tolerance)
        assert beyond.size == 0, f"{c}: points {beyond} moved by {np.nanmax(moved[beyond], axis=1)} deg"
