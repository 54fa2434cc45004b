"""Every shipped config and sweep still gives the results recorded in ``tests/data/shipped_results.json``.

The record is what the command line printed and stored when it was made (its generator,
``tests/data/make_shipped_results.py``, says how to remake it after a change meant to change results).
Final errors agree to the printed digits: within half a unit of the tables' last digit (0.005 deg).
NO's on a few sweep points is allowed twice its recorded rounding sensitivity where that is larger: the
spread of its final error when the plan changes by rounding alone (``no_sensitivity`` in the record).
"""

from __future__ import annotations

import importlib.util
import json

import numpy as np
import pytest

from .conftest import ROOT

DATA = ROOT / "tests" / "data"
PRINTED = 0.005  # deg (m for the cart): half a unit of the tables' two decimals
SENSITIVITY_FACTOR = 2.0  # what a sensitive NO point may move, in units of its recorded spread


def _generator():
    spec = importlib.util.spec_from_file_location("make_shipped_results", DATA / "make_shipped_results.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_shipped_configs_and_sweeps_give_the_recorded_results(tmp_path):
    recorded = json.loads((DATA / "shipped_results.json").read_text())
    now = _generator().collect(tmp_path)
    assert now["configs"].keys() == recorded["configs"].keys() and now["sweeps"].keys() == recorded["sweeps"].keys()
    for name, rec in recorded["configs"].items():
        assert now["configs"][name]["u_hat_norm"] == pytest.approx(rec["u_hat_norm"], rel=1e-9), name
        assert now["configs"][name]["final_errors"].keys() == rec["final_errors"].keys()
        for c, errors in rec["final_errors"].items():
            np.testing.assert_allclose(now["configs"][name]["final_errors"][c], errors, rtol=0, atol=PRINTED,
                                       err_msg=f"{name} {c}")
    for name, rec in recorded["sweeps"].items():
        assert now["sweeps"][name].keys() == rec.keys()
        for c, errors in rec.items():
            errors = np.array(errors, dtype=float)
            tolerance = np.full(len(errors), PRINTED)
            if c == "no":
                tolerance = np.maximum(tolerance, SENSITIVITY_FACTOR * np.array(recorded["no_sensitivity"][name]))
            moved = np.abs(np.array(now["sweeps"][name][c], dtype=float) - errors)
            assert np.array_equal(np.isnan(moved), np.isnan(errors)), f"{name} {c}: other points diverge"
            beyond = np.flatnonzero(np.nanmax(moved, axis=1, initial=0.0) > tolerance)
            assert beyond.size == 0, f"{name} {c}: points {beyond} moved by {np.nanmax(moved[beyond], axis=1)} deg"
