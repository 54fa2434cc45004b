"""One sample of the nonlinear online optimisation (section V) in one compiled call.

:func:`no_sample` does what :class:`~underact_cli.core.controllers.ShrinkingHorizonNO` does for a sample
without a time budget: the prediction ``x~_k = f(y_{k-1}, u_{k-1})`` (section V-B), the starts in their
order (eq. 19 or ``u_hat`` at a sub-interval's start, the guard between them, the previous solution
shifted, the last input held), each clipped to the input limits, and the Levenberg-Marquardt iterations
(eq. 15, :func:`~underact_cli.core.kernels.lm_solve`) from the first start whose rollout exists. The
Python controller calls it once per sample; the numbers are those of its Python path, to the last bit
(the same kernels in the same order; tests compare the two).
"""

from __future__ import annotations

import numpy as np

from .kernels import distance, gain_correction, jit, lm_solve, rollout

#: Layout of ``no_sample``'s ``stats``: LM steps tried, ``||e||`` before and after, starts passed over.
STEPS, BEFORE, AFTER, PASSED = 0, 1, 2, 3


@jit
def _clipped(r, lower, upper, out):
    """``out = clip(r, lower, upper)`` per input column, as ``np.clip`` (a NaN stays NaN)."""
    for b in range(r.shape[0]):
        for c in range(r.shape[1]):
            v = r[b, c]
            if v < lower[c]:
                v = lower[c]
            if v > upper[c]:
                v = upper[c]
            out[b, c] = v


@jit
def _end_residual(kind, mode, params, free, known, inp, n, x, r, substeps, h):
    """Whether the rollout of ``r`` from ``x`` (without Jacobians) exists, and its final state ``f^[m](x, r)``."""
    X = np.empty((r.shape[0] + 1, 2 * n))
    Z = np.empty((1, 1))
    ok = rollout(kind, mode, params, free, known, inp, n, x, r, np.int64(1), substeps, h, np.bool_(False), X, Z)
    return ok, X[r.shape[0]]


@jit
def no_sample(kind, mode, params, free, known, inp, n, substeps, h, y, u_last, predict, u_hat, R, x_ref,
              r_prev, target, guarded, mu, adaptive, factor, max_steps, tol, lower, upper, r_out, stats):
    """The input sequence NO computes for one sample, from the measurement before it.

    Parameters
    ----------
    kind, mode, params, free, known, inp, n : model arguments
        See :mod:`underact_cli.core.kernels`.
    substeps, h : int, float
        RK4 steps per sample and their length [s].
    y : (2n,) the measurement ``y_{k-1}`` (``predict``) or the state to start from (``y_0``).
    u_last : (n_u,) the input applied over the sample before.
    predict : bool, start from ``f(y, u_last)`` (section V-B) rather than ``y``.
    u_hat : (H, n_u) the feedforward over the remaining horizon of H samples.
    R : (H n_u, 2n) the sub-interval's gain at its first sample (eq. 19), (0, 2n) after it.
    x_ref : (2n,) ``x_hat`` at this sample (for eq. 19).
    r_prev : (H + 1, n_u) the previous sample's solution (read after a sub-interval's first sample).
    target : (2n,) ``x_hat`` at the sub-interval's end.
    guarded : bool, start from ``u_hat`` where its predicted residual is smaller than eq. (19)'s.
    mu, adaptive, factor, max_steps, tol : the iterations' settings (:func:`lm_solve`).
    lower, upper : (n_u,) input limits.
    r_out : (H, n_u) output, the solution.
    stats : (4,) output, see ``STEPS, BEFORE, AFTER, PASSED``.

    Returns
    -------
    bool : False if the prediction's rollout failed (nothing else is computed then).
    """
    nx = 2 * n
    H, n_u = u_hat.shape
    x = np.empty(nx)
    if predict:
        held = np.empty((1, n_u))
        held[0, :] = u_last
        ok, x_end = _end_residual(kind, mode, params, free, known, inp, n, y, held, substeps, h)
        if not ok:
            return False
        x[:] = x_end
    else:
        x[:] = y
    starts = np.empty((3, H, n_u))
    if R.shape[0] > 0:  # a sub-interval's first sample: eq. (19), then u_hat
        correction = np.empty(R.shape[0])
        gain_correction(R, x, x_ref, correction)
        for b in range(H):
            for c in range(n_u):
                starts[0, b, c] = u_hat[b, c] + correction[b * n_u + c]
                starts[1, b, c] = u_hat[b, c]
        if guarded:
            ok_el, x_el = _end_residual(kind, mode, params, free, known, inp, n, x, starts[0], substeps, h)
            ok_hat, x_hat = _end_residual(kind, mode, params, free, known, inp, n, x, starts[1], substeps, h)
            res_el = distance(x_el, target) if ok_el else np.inf
            res_hat = distance(x_hat, target) if ok_hat else np.inf
            if res_hat < res_el:
                for b in range(H):
                    for c in range(n_u):
                        starts[0, b, c], starts[1, b, c] = starts[1, b, c], starts[0, b, c]
    else:  # the previous solution without its first element, then u_hat
        for b in range(H):
            for c in range(n_u):
                starts[0, b, c] = r_prev[b + 1, c]
                starts[1, b, c] = u_hat[b, c]
    for b in range(H):
        for c in range(n_u):
            starts[2, b, c] = u_last[c]
    X = np.empty((H + 1, nx))
    Z = np.empty((nx, nx + H * n_u))
    r_try = np.empty((H, n_u))
    mu_io = np.empty(1)
    out = np.empty(3)
    for passed in range(3):
        _clipped(starts[passed], lower, upper, r_out)
        mu_io[0] = mu
        if lm_solve(kind, mode, params, free, known, inp, n, x, r_out, target, substeps, h, mu_io, adaptive,
                    factor, max_steps, tol, lower, upper, X, Z, r_try, out):
            stats[STEPS], stats[BEFORE], stats[AFTER], stats[PASSED] = out[2], out[0], out[1], passed
            return True
    # no start has a rollout: the last input held, without iterations
    r_out[:, :] = starts[2]
    stats[STEPS], stats[BEFORE], stats[AFTER], stats[PASSED] = 0.0, np.inf, np.inf, 3.0
    return True
