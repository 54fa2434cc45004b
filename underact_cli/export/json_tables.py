"""The tables of an exported controller as JSON, for other languages.

Numbers are written at full precision (the shortest decimal that reads back to
the same ``double``); a missing input limit is ``null``.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from ..version import __version__
from .tables import ControllerTables

#: The file an export to JSON writes.
JSON_FILE = "ua_controller.json"


def _limit(values: np.ndarray) -> list[float | None]:
    return [None if np.isinf(v) else float(v) for v in values]


def controller_json(t: ControllerTables) -> dict[str, Any]:
    """The JSON document of an export.

    Parameters
    ----------
    t : ControllerTables
        What to export.

    Returns
    -------
    dict
        ``format``, ``provenance``, ``units``, ``robot`` (the config's section), ``model`` (the kernels'
        parameters, named), ``timing``, ``limits``, ``no`` (NO's settings) and the tables ``u`` (N, n_u),
        ``x_hat`` (N + 1, 2n) and ``R`` (a m, m_S n_u, 2n).
    """
    m = t.model
    return {
        "format": "underact-controller", "underact_version": __version__, "name": t.name,
        "provenance": t.provenance,
        "units": f"SI (rad, m, s); state x = [q, q'] with relative joint angles; input u: {t.input_units}",
        "robot": t.robot,
        "model": {"kind": t.kind.name, "input": t.input_mode, "n": int(m.n), "params": [float(v) for v in m.params],
                  "param_names": t.param_names, "free": [int(i) for i in m.free],
                  "known": [int(i) for i in m.known], "input_index": [int(i) for i in m.inp],
                  "substeps": t.substeps, "h": t.h},
        "timing": t.timing,
        "limits": {"lower": _limit(t.lower), "upper": _limit(t.upper)},
        "no": {"mu": t.no.mu, "iterations": t.no.iterations, "adaptive": t.no.adaptive, "guarded": t.no.guarded,
               "tolerance": t.no.tolerance, "damping_factor": t.no.factor, "time_budget": t.no.time_budget},
        "u": t.u.tolist(), "x_hat": t.x_hat.tolist(), "R": t.R.tolist(),
    }


def render_json(t: ControllerTables) -> dict[str, str]:
    """The files of a JSON export: :data:`JSON_FILE` to its text."""
    return {JSON_FILE: json.dumps(controller_json(t), indent=1, allow_nan=False) + "\n"}
