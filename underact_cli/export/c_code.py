"""The C99 sources of an exported controller.

The engine (``c/ua_controller.c``: RK4 with sensitivities, LM and the three
controllers), the model's inverse dynamics (``c/<robot kind>.c``, inserted into
it) and the driver (``c/ua_example.c``) are fixed C files of this package; an
export fills in the motion: the sizes in the header, and the
model's parameters and the motion's tables as ``static const`` arrays at full
precision (each ``double`` written as the shortest decimal that reads back to
it, so the C sees the same numbers as Python).
"""

from __future__ import annotations

from importlib.resources import files
from string import Template
from textwrap import fill

import numpy as np

from ..core.kernels import TORQUE
from .tables import ControllerTables

#: The files every export to C writes (one of a simulation file adds :func:`replay_files`).
C_FILES = ("ua_controller.h", "ua_controller.c", "ua_example.c", "README.md")


def replay_files(runs: dict[str, tuple[np.ndarray, np.ndarray]]) -> dict[str, str]:
    """For each run of a simulation file, its measurements as the driver reads them and its inputs as the
    driver prints them: ``measured_<c>.txt`` (lines ``k y_1 ... y_NX``) and ``inputs_<c>.txt``
    (``u_1 ... u_NU``, ``%.17g``), over the samples the run had before any divergence.

    Parameters
    ----------
    runs : dict of str to (ndarray (N + 1, 2n), ndarray (N, n_u))
        ``y`` and ``u`` of each controller's run.

    Returns
    -------
    dict of str to str
        File name to text.
    """
    files: dict[str, str] = {}
    for c, (y, u) in runs.items():
        ran = int(np.argmin(np.all(np.isfinite(u), axis=1))) if not np.all(np.isfinite(u)) else len(u)
        files[f"measured_{c}.txt"] = "".join(f"{k} " + " ".join(f"{v:.17g}" for v in y[k]) + "\n" for k in range(ran))
        files[f"inputs_{c}.txt"] = "".join(" ".join(f"{v:.17g}" for v in u[k]) + "\n" for k in range(ran))
    return files


def _template(name: str) -> Template:
    return Template(files(__package__).joinpath("c", name).read_text())


def c_double(value: float) -> str:
    """A C literal of the double ``value`` that reads back to it exactly (``INFINITY`` for an infinite one)."""
    value = float(value)
    if np.isinf(value):
        return "INFINITY" if value > 0 else "-INFINITY"
    return repr(value)


def _initializer(values: np.ndarray, depth: int = 1) -> str:
    """A C initializer of the array ``values``: nested braces, one innermost row per line."""
    values = np.asarray(values)
    if values.ndim == 1:
        items = [c_double(v) for v in values] if values.dtype.kind == "f" else [str(int(v)) for v in values]
        return "{" + ", ".join(items) + "}"
    indent = "    " * depth
    rows = ",\n".join(indent + _initializer(row, depth + 1) for row in values)
    return "{\n" + rows + "\n" + "    " * (depth - 1) + "}"


def _array(ctype: str, name: str, dims: str, values: np.ndarray, comment: str) -> str:
    """``static const ctype name[dims] = {...};`` with the values' shape."""
    return f"/* {comment} */\nstatic const {ctype} {name}{dims} = {_initializer(values)};\n"


def _params(tables: ControllerTables) -> str:
    lines = [f"    {c_double(v)}, /* {name} */" for v, name in zip(tables.model.params, tables.param_names)]
    return ("/* the robot's parameters in the kernels' layout */\n"
            f"static const double ua_params[{len(lines)}] = {{\n" + "\n".join(lines) + "\n};\n")


def _indices(name: str, values: np.ndarray, comment: str) -> str:
    """An index table; a placeholder entry where it is empty (C has no empty arrays)."""
    if len(values) == 0:
        return f"/* {comment}: none */\nstatic const int {name}[1] = {{-1}};\n"
    return f"/* {comment} */\nstatic const int {name}[{len(values)}] = {{{', '.join(str(int(v)) for v in values)}}};\n"


def _tables(t: ControllerTables) -> str:
    m = t.model
    torque = m.mode == TORQUE
    defines = [
        f"#define UA_MODE {m.mode} /* {'torque' if torque else 'acceleration'} input */",
        f"#define UA_NF {len(m.free)} /* joints whose accelerations the dynamics give */",
        f"#define UA_NK {len(m.known)} /* joints whose accelerations are the input */",
        f"#define UA_SUBSTEPS {t.substeps} /* RK4 steps per controller sample */",
        f"#define UA_H {c_double(t.h)} /* RK4 step T_S / substeps [s] */",
        f"#define UA_NO_ADAPTIVE {int(t.no.adaptive)} /* NO's damping: 1 Marquardt's adaptive mu, 0 fixed mu_NO */",
        f"#define UA_NO_GUARDED {int(t.no.guarded)} /* NO's start: 1 eq. (19) or u_hat, the closer; 0 eq. (19) */",
        f"#define UA_NO_FACTOR {c_double(t.no.factor)} /* factor of the adaptive damping */",
        f"#define UA_NO_TOLERANCE {c_double(t.no.tolerance)} /* residual at which NO's iterations stop */",
    ]
    parts = ["\n".join(defines) + "\n", _params(t),
             _indices("ua_free", m.free, "joints solved for, in the order of M_FF")]
    parts.append(_indices("ua_known", m.known, "joints whose acceleration is the input, in the input's order"))
    if torque:
        parts.append(_indices("ua_inp", m.inp, "each joint's input index, -1 for a passive joint"))
    parts += [
        _array("double", "ua_lower", "[UA_NU]", t.lower, "input limits, lower"),
        _array("double", "ua_upper", "[UA_NU]", t.upper, "input limits, upper"),
        _array("double", "ua_u", "[UA_N_SAMPLES * UA_NU]", t.u.ravel(),
               f"the feedforward u_hat at every controller sample, {t.input_units}"),
        _array("double", "ua_x_hat", "[UA_N_SAMPLES + 1][UA_NX]", t.x_hat,
               "the ideal states x_hat_k = [q, q'] at t = k T_S [rad, rad/s; m, m/s]"),
        _array("double", "ua_R", "[UA_N_SUB][UA_M_S * UA_NU][UA_NX]", t.R,
               "the tracking gains R_j (eq. 10), one per sub-interval j"),
    ]
    return "\n".join(parts)


def render_c(t: ControllerTables, runs: dict[str, tuple[np.ndarray, np.ndarray]] | None = None) -> dict[str, str]:
    """The C sources and the README of an export, with the runs to check them on.

    Parameters
    ----------
    t : ControllerTables
        What to export.
    runs : dict of str to (ndarray, ndarray), optional
        ``y`` and ``u`` of the simulation's runs by controller (see :func:`replay_files`).

    Returns
    -------
    dict of str to str
        File name to text: each of :data:`C_FILES`, and the files of :func:`replay_files`.
    """
    tm = t.timing
    sizes = {"provenance": t.provenance, "input_units": t.input_units, "n": t.model.n, "nx": 2 * t.model.n,
             "n_u": t.u.shape[1], "m_S": tm["m_S"], "n_sub": tm["n_sub_intervals"], "n_samples": tm["n_samples"],
             "T_S": c_double(tm["T_S"]), "iterations": t.no.iterations, "mu": c_double(t.no.mu)}
    n_u = t.u.shape[1]
    readme = {**sizes, "name": t.name, "inputs": f"{n_u} input{'s' if n_u > 1 else ''}",
              "u_list": "u_1" if n_u == 1 else f"u_1 ... u_{n_u}", "kind": t.kind.name.replace("_", " "),
              "input_mode": t.input_mode,
              "T_S_ms": f"{tm['T_S'] * 1e3:g}", "duration": f"{tm['T'] * tm['m']:g}",
              "damping": "adaptive (Marquardt)" if t.no.adaptive else "fixed mu_NO",
              "start": "eq. (19) or u_hat, the closer" if t.no.guarded else "eq. (19)",
              "limits": ("none" if np.all(np.isinf(t.upper))
                         else ", ".join(f"|u_{i + 1}| <= {v:g}" for i, v in enumerate(t.upper))),
              "check": _check_paragraph(sorted(runs or {})),
              "time_budget": ("" if t.no.time_budget is None else
                              f"\nThe config's `controllers.no.time_budget` ({t.no.time_budget:g} s) is not part "
                              "of the export: the C controller keeps the iteration budget, and a deadline is the "
                              "target's clock.\n")}
    return {"ua_controller.h": _template("ua_controller.h").substitute(sizes),
            "ua_controller.c": _template("ua_controller.c").substitute(
                provenance=t.provenance, tables=_tables(t),
                dynamics=files(__package__).joinpath("c", t.kind.c_dynamics).read_text()),
            "ua_example.c": files(__package__).joinpath("c", "ua_example.c").read_text(),
            "README.md": _template("README.md").substitute(readme), **replay_files(runs or {})}


def _check_paragraph(controllers: list[str]) -> str:
    """The README's paragraph on checking the C against the simulation's runs."""
    if not controllers:
        return fill("Fed the measurements `/runs/<controller>/y` of a simulation file of this motion, it prints "
                    "the inputs `/runs/<controller>/u`; an export of the simulation file writes them beside the "
                    "sources.", 110)
    example = "no" if "no" in controllers else controllers[0]
    text = fill(f"The simulation's runs are here, as `measured_<c>.txt` and `inputs_<c>.txt` for "
                f"{', '.join(controllers)}. Fed a run's measurements, the driver prints its inputs to the last bit "
                f"where it is compiled without fused multiply-add (as `cc -std=c99` does on x86-64):", 110)
    return f"{text}\n\n    ./ua_example {example} < measured_{example}.txt | cmp - inputs_{example}.txt && echo same"
