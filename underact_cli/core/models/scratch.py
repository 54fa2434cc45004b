"""What the compiled kernels and the models' compiled dynamics share: the decorators, the layout of the
scratch arrays, and the friction term.

Each model's compiled inverse dynamics (``mass_bias`` and ``id_jacobians`` in its module) fills the layers
``MASS`` (the mass matrix), ``JQ`` and ``JQD`` (dID/dq and dID/dq') of ``mats`` (6, n, n) and the rows
``BIAS`` (c + g + d) and ``DFRIC`` (d d/dq', diagonal) of ``vec`` (6, n); the other layers and rows are
its own scratch. :mod:`underact_cli.core.kernels` selects the model by its kernel id.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# Strict IEEE arithmetic (no fast-math): every operation is rounded as written, in the order written,
# and sin, cos, tanh are libm's. So the kernels' own arithmetic is the same on every processor (fast-math's
# reassociated, fused and vectorised sums depend on the CPU's vector width; libm's code, chosen per
# processor, still is not), and the exported C (underact_cli/export/c/ua_controller.c, the same loops)
# computes the same numbers as these kernels with the same libm.
jit = njit(cache=True, error_model="numpy")
# Small helpers of the dynamics are inlined into their callers at numba's IR level: a call
# between compiled functions still pays reference counting for each array argument.
inline = njit(cache=True, error_model="numpy", inline="always")

# layers of the matrix scratch ``mats`` (6, n, n): mass matrix, dID/dq, dID/dq',
# Cholesky factor of M_FF, cos and sin of the absolute-angle differences
MASS, JQ, JQD, LF, CD, SD = 0, 1, 2, 3, 4, 5
# rows of the per-joint vector scratch ``vec`` (6, n)
COS, SIN, OMEGA, ALPHA, BIAS, DFRIC = 0, 1, 2, 3, 4, 5



@inline
def add_friction(params, n, x, vec):
    """bias += b q' + c tanh(q'/eps), and its derivative d/dq' (diagonal)."""
    eps = params[2 * n]
    for i in range(n):
        t = np.tanh(x[n + i] / eps)
        vec[BIAS, i] += params[i] * x[n + i] + params[n + i] * t
        vec[DFRIC, i] = params[i] + params[n + i] * (1.0 - t * t) / eps


