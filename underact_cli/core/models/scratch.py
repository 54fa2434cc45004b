"""What the compiled kernels and the models' compiled dynamics share: the decorators, the layout of the
scratch arrays, and the friction term.

Each model's compiled inverse dynamics (``mass_bias`` and ``id_jacobians`` in its module) fills the layers
``MASS`` (the mass matrix), ``JQ`` and ``JQD`` (dID/dq and dID/dq') of ``mats`` (6, n, n) and the rows
``BIAS`` (c + g + d) and ``DFRIC`` (d d/dq', diagonal) of ``vec`` (6, n); the other layers and rows are
its own scratch. :mod:`underact_cli.core.kernels` selects the model by its kernel id.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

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

#: The modules of compiled code, which inline or call one another's functions.
_COMPILED = ("kernels", "shrinking_horizon", "closed_loop", "clock")


def compiled_sources() -> list[Path]:
    """The source files of the compiled code: the kernels, NO's sample, the closed loop, its clock and the
    models' dynamics."""
    core = Path(__file__).parents[1]
    return [core / f"{name}.py" for name in _COMPILED] + sorted((core / "models").glob("*.py"))


def drop_stale_cache() -> None:
    """Remove the cached compiled code of :data:`_COMPILED` where any of :func:`compiled_sources` changed since
    it was compiled.

    numba keys a function's cached code by its own file's time stamp, but the code holds what it inlines or
    calls from other files (the models' dynamics in the kernels, the kernels in NO's sample): edited there, the
    cache would serve the old dynamics. A hash of all the sources, kept beside the cache, tells. (The
    generated per-model kernels of :mod:`..sized_kernels` live in a folder named by the same sources' hash.)
    """
    from numba.core.caching import CacheImpl

    sources = compiled_sources()
    digest = hashlib.sha256(b"".join(p.read_bytes() for p in sources)).hexdigest()
    kernels = sources[0]
    for locator_class in CacheImpl._locator_classes:  # numba's own choice of the cache folder, in its order
        locator = locator_class.from_function(drop_stale_cache, str(kernels))
        if locator is not None:
            break
    else:
        return
    folder = Path(locator.get_cache_path())
    stamp = folder / "compiled_sources.sha256"
    try:
        if stamp.read_text() == digest:
            return
    except OSError:
        pass
    try:
        for name in _COMPILED:
            for cached in [*folder.glob(f"{name}.*.nbi"), *folder.glob(f"{name}.*.nbc")]:
                cached.unlink(missing_ok=True)
        folder.mkdir(parents=True, exist_ok=True)
        stamp.write_text(digest)
    except OSError:  # a cache that cannot be written: numba compiles in memory then
        pass


drop_stale_cache()

# layers of the matrix scratch ``mats`` (6, n, n): mass matrix, dID/dq, dID/dq',
# LDL^T factors of M_FF, cos and sin of the absolute-angle differences
MASS, JQ, JQD, LF, CD, SD = 0, 1, 2, 3, 4, 5
# rows of the per-joint vector scratch ``vec`` (6, n)
COS, SIN, OMEGA, ALPHA, BIAS, DFRIC = 0, 1, 2, 3, 4, 5

#: tanh's rational approximation on |x| <= 0.625 (Moshier's Cephes library): tanh(x) = x + x^3 P(x^2)/Q(x^2),
#: relative error below 3e-16 there.
TANH_P = (-1.61468768441708447952e3, -9.92877231001918586564e1, -9.64399179425052238628e-1)
TANH_Q = (4.84406305325125486048e3, 2.23548839060100448583e3, 1.12811678491632931402e2)


@inline
def tanh(x):
    """tanh(x) within 2 ulp of libm's: beyond |x| = 0.625 as ``1 - 2 / (exp(2|x|) + 1)`` (one ``exp``, the
    only call), within it the rational approximation :data:`TANH_P`, :data:`TANH_Q`, inline; 1 in magnitude
    from |x| = 22. libm's own tanh goes through expm1 and costs the rollout about a fifth of its time (the
    dry friction's tanh is on the path from one RK4 stage to the next)."""
    a = abs(x)
    if a > 0.625:
        z = 1.0 if a >= 22.0 else 1.0 - 2.0 / (np.exp(2.0 * a) + 1.0)
        return z if x > 0.0 else -z
    s = x * x
    p = TANH_P[0] + s * (TANH_P[1] + s * TANH_P[2])
    q = TANH_Q[0] + s * (TANH_Q[1] + s * (TANH_Q[2] + s))
    return x + x * s * (p / q)


@inline
def add_friction(params, n, x, vec, first):
    """bias += b q' + c tanh(q'/eps), and its derivative d/dq' (diagonal), for joints ``first`` to ``n - 1``."""
    eps = params[2 * n]
    for i in range(first, n):
        t = tanh(x[n + i] / eps)
        vec[BIAS, i] += params[i] * x[n + i] + params[n + i] * t
        vec[DFRIC, i] = params[i] + params[n + i] * (1.0 - t * t) / eps


