"""Compiled kernels: dynamics, their exact derivatives, and RK4 with sensitivities.

Everything here is ``numba.njit(cache=True)``: compiled once per machine and
loaded from the on-disk cache by every later process. The kernels take a model
as plain arrays (see :meth:`PlanarArm.kernel_params`), the *model arguments*:

``kind``      model id (0 planar arm, 1 cart-pole)
``mode``      0 torque input, 1 acceleration input
``params``    flat float64 parameters, ``[b (n), c (n), eps, model-specific...]``
``free``      joints whose accelerations are solved for (all joints in torque
              mode, the passive ones in acceleration mode)
``known``     joints whose accelerations are the input (none in torque mode)
``inp``       for each joint, its input index or -1
``n``         number of joints

Derivatives are exact: the accelerations are differentiated through the
inverse dynamics ``ID(q, q', q'') = M(q) q'' + c + g + d`` by implicit
differentiation, and the RK4 map by the chain rule through its stages
(forward sensitivities), so ``A = d f^[m]/d x_0`` and ``S = d f^[m]/d u`` are
those of the discrete map actually computed, to rounding.

Performance note: scratch arrays are allocated once per rollout and packed
into a few stacked arrays indexed with named layer constants. Every array
argument of a compiled call costs an atomic reference-count increment and
decrement, which dominated the run time in profiling; few arguments and no
views inside the hot loops keep that small.
"""

from __future__ import annotations

import numpy as np

from .models import cart_pole, planar_arm
from .models.planar_arm import KIND_PLANAR_ARM as PLANAR_ARM
from .models.scratch import BIAS, DFRIC, JQ, JQD, LF, MASS, inline, jit  # noqa: F401 (DFRIC: the layout in full)

TORQUE = 0
ACCELERATION = 1


# ---------------------------------------------------------------------------
# the model's inverse dynamics, by kernel id:  M(q), bias = c + g + d, and dID/dq, dID/dq'
# (each model's module holds its own: adding a model is one branch in each of these two)
# ---------------------------------------------------------------------------
@inline
def _mass_bias(kind, params, n, x, mats, vec, first):
    if kind == PLANAR_ARM:
        planar_arm.mass_bias(params, n, x, mats, vec, first)
    else:
        cart_pole.mass_bias(params, n, x, mats, vec, first)


@inline
def _id_jacobians(kind, params, n, x, mats, vec, D, first):
    if kind == PLANAR_ARM:
        planar_arm.id_jacobians(params, n, x, mats, vec, D, first)
    else:
        cart_pole.id_jacobians(params, n, x, mats, vec, D, first)


# ---------------------------------------------------------------------------
# small dense linear algebra (LDL^T), kept inside compiled code
# ---------------------------------------------------------------------------
@inline
def ldl_inplace(A, a, n):
    """``A[a, :n, :n] = L D L^T`` in place for a symmetric positive definite A: the unit lower triangle of
    L below the diagonal, ``D^-1`` on it (no square roots; a solve multiplies by it); False if A is not
    positive definite."""
    for j in range(n):
        d = A[a, j, j]
        for k in range(j):
            d -= A[a, j, k] * A[a, j, k] / A[a, k, k]
        if not d > 0.0:
            return False
        A[a, j, j] = 1.0 / d
        for i in range(j + 1, n):
            s = A[a, i, j]
            for k in range(j):
                s -= A[a, i, k] * A[a, j, k] / A[a, k, k]
            A[a, i, j] = s / d
    return True


@inline
def ldl_solve_inplace(F, a, n, B, c0, c1):
    """Solve ``L D L^T X = B[:n, c0:c1]`` in place, with ``F[a]`` from :func:`ldl_inplace` (no division)."""
    for c in range(c0, c1):
        for i in range(n):
            s = B[i, c]
            for k in range(i):
                s -= F[a, i, k] * B[k, c]
            B[i, c] = s
        for i in range(n - 1, -1, -1):
            s = B[i, c] * F[a, i, i]
            for k in range(i + 1, n):
                s -= F[a, k, i] * B[k, c]
            B[i, c] = s


# ---------------------------------------------------------------------------
# forward dynamics with exact Jacobians
# ---------------------------------------------------------------------------
@jit
def make_scratch(n, n_u):
    """Scratch for :func:`forward_dynamics`: ``(mats (6, n, n), vec (6, n), rhs, D)``.

    ``rhs`` and ``D`` are (n, 1 + 2n + n_u); ``D`` receives the result
    ``[q'' | dq''/dq | dq''/dq' | dq''/du]``.
    """
    nc = 1 + 2 * n + n_u
    return np.zeros((6, n, n)), np.zeros((6, n)), np.zeros((n, nc)), np.zeros((n, nc))


@jit
def forward_dynamics(kind, mode, params, free, known, inp, n, x, u, with_jac, mats, vec, rhs, D):
    """Accelerations q'' at state x = [q, q'] under input u, and their Jacobians.

    The result is ``D[:, 0]`` = q'' (n,) and, with ``with_jac``,
    ``D[:, 1:1+n]`` = dq''/dq, ``D[:, 1+n:1+2n]`` = dq''/dq',
    ``D[:, 1+2n:]`` = dq''/du. Returns False if the free block of the mass
    matrix is not positive definite.
    """
    n_u = u.shape[0]
    nf = free.shape[0]
    nk = known.shape[0]
    nc = 1 + 2 * n + n_u
    # the free rows alone enter below: the model's terms from the first free joint on (a known joint's own
    # bias and friction, before it, are not needed)
    first = n
    for r in range(nf):
        first = min(first, free[r])
    _mass_bias(kind, params, n, x, mats, vec, first)
    # known rows: q''_K = u, so dq''_K/d(q, q') = 0 and dq''_K/du = I
    for r in range(nk):
        i = known[r]
        for c in range(nc):
            D[i, c] = 0.0
        D[i, 0] = u[r]
        D[i, 1 + 2 * n + r] = 1.0
    # free rows (section II):  M_FF q''_F = B_F u - bias_F - M_FK q''_K
    for r in range(nf):
        i = free[r]
        s = -vec[BIAS, i]
        for c in range(nk):
            s -= mats[MASS, i, known[c]] * u[c]
        if inp[i] >= 0:  # its torque (torque mode), or a force on a passive joint (a plant's pushes)
            s += u[inp[i]]
        rhs[r, 0] = s
        for c in range(nf):
            mats[LF, r, c] = mats[MASS, i, free[c]]
    if not ldl_inplace(mats, LF, nf):
        return False
    ldl_solve_inplace(mats, LF, nf, rhs, 0, 1)
    for r in range(nf):
        D[free[r], 0] = rhs[r, 0]
    if not with_jac:
        return True
    # implicit differentiation of ID_F(q, q', q'') = B_F u:
    #   M_FF dq''_F = -dID_F/dq dq - dID_F/dq' dq' + (B_F - M_FK) du
    _id_jacobians(kind, params, n, x, mats, vec, D, first)
    for r in range(nf):
        i = free[r]
        for c in range(n):
            rhs[r, 1 + c] = -mats[JQ, i, c]
            rhs[r, 1 + n + c] = -mats[JQD, i, c]
        for c in range(n_u):
            if mode == TORQUE:
                rhs[r, 1 + 2 * n + c] = 1.0 if inp[i] == c else 0.0
            else:
                rhs[r, 1 + 2 * n + c] = -mats[MASS, i, known[c]]
    ldl_solve_inplace(mats, LF, nf, rhs, 1, nc)
    for r in range(nf):
        for c in range(1, nc):
            D[free[r], c] = rhs[r, c]
    return True


# ---------------------------------------------------------------------------
# RK4 step with sensitivities and the m-step map
# ---------------------------------------------------------------------------
@jit
def rollout(kind, mode, params, free, known, inp, n, x0, u, block_len, substeps, h, with_jac, X, Z):
    """Zero-order-hold rollout and the exact Jacobians of its final state.

    Parameters
    ----------
    x0 : (2n,) initial state.
    u : (n_blocks, n_u) inputs; block b is held for ``block_len`` samples.
    block_len, substeps : samples per block and RK4 steps per sample.
    h : RK4 step length [s] (sample time / substeps).
    X : (n_blocks * block_len + 1, 2n) output, the state at every sample.
    Z : (2n, 2n + n_blocks * n_u) output, ``[A, S]`` of the final state
        (untouched unless ``with_jac``).

    Returns
    -------
    bool : False if the state became non-finite or the mass matrix lost
        positive definiteness on the way.
    """
    nx = 2 * n
    n_blocks, n_u = u.shape
    nz = nx + n_u
    nf, nk = free.shape[0], known.shape[0]
    mats, vec, rhs, D = make_scratch(n, n_u)
    ks = np.zeros((5, nx))
    dks = np.zeros((5, nx, nx + n_u))
    xcur = np.zeros(nx)
    xs = np.zeros(nx)
    ucur = np.zeros(n_u)
    tmp = np.zeros((nx, Z.shape[1]) if with_jac else (1, 1))
    for i in range(nx):
        xcur[i] = x0[i]
        X[0, i] = x0[i]
    if with_jac:
        for i in range(nx):
            for c in range(Z.shape[1]):
                Z[i, c] = 1.0 if i == c else 0.0
        for r in range(nk):  # dk_s's velocity row of a known joint: K_s's row [0 | e_r] (its q'' is u_r)
            for stage in range(4):
                dks[stage, n + known[r], nx + r] = 1.0
    sample = 0
    for b in range(n_blocks):
        for c in range(n_u):
            ucur[c] = u[b, c]
        ncols = nx + (b + 1) * n_u  # columns of later blocks are still zero
        for _ in range(block_len):
            for _s in range(substeps):
                # one classical RK4 step of length h under constant u (zero-order hold), written out here
                # rather than called: a call, even an inlined one, binds its array arguments, and each
                # binding costs an atomic reference-count increment and decrement per step.
                # ks (5, 2n) holds the stage slopes in rows 0-3 and the new state in row 4; xs (2n,) each
                # stage's state. With with_jac, dks (5, 2n, 2n + n_u) holds the stage derivatives
                # dk_s = K_s (W + c_s h dk_{s-1}) + [0 | U_s] in layers 0-3 (K_s the Jacobian of the
                # continuous dynamics at stage s, W = [I | 0]) and Phi = [d x_next/d x, d x_next/d u] in
                # layer 4.
                ok = True
                for stage in range(4):
                    coef = 0.0 if stage == 0 else (1.0 if stage == 3 else 0.5)
                    for i in range(nx):
                        xs[i] = xcur[i] + coef * h * ks[stage - 1, i] if stage > 0 else xcur[i]
                    ok &= forward_dynamics(kind, mode, params, free, known, inp, n, xs, ucur, with_jac, mats, vec,
                                           rhs, D)
                    for i in range(n):
                        ks[stage, i] = xs[n + i]
                        ks[stage, n + i] = D[i, 0]
                    if not with_jac:
                        continue
                    # Y = W + c_s h dk_{s-1}, built in layer 4 (free until the end of the step)
                    ch = coef * h
                    for i in range(nx):
                        for col in range(nz):
                            dks[4, i, col] = ch * dks[stage - 1, i, col] if stage > 0 else 0.0
                        dks[4, i, i] += 1.0
                    # dk_s = K_s Y + [0 | U_s],  K_s Y = [Y_bottom; Jq Y_top + Jv Y_bottom]; a known joint's
                    # rows of Jq and Jv are zero (its q'' is its input)
                    for i in range(n):
                        for col in range(nz):
                            dks[stage, i, col] = dks[4, n + i, col]
                    for r in range(nf):  # (a known joint's velocity rows, [0 | e_r], are set once above)
                        i = free[r]
                        for col in range(nz):
                            dks[stage, n + i, col] = D[i, 1 + col] if col >= nx else 0.0
                        for j in range(n):
                            jq, jv = D[i, 1 + j], D[i, 1 + n + j]
                            for col in range(nz):
                                dks[stage, n + i, col] += jq * dks[4, j, col] + jv * dks[4, n + j, col]
                for i in range(nx):
                    ks[4, i] = xcur[i] + h / 6.0 * (ks[0, i] + 2.0 * ks[1, i] + 2.0 * ks[2, i] + ks[3, i])
                if with_jac:
                    # Phi = I + h/6 (dk_0 + 2 dk_1 + 2 dk_2 + dk_3): a free joint's rows whole, a known joint's
                    # from the first column the update of Z below reads (its position row's velocity column,
                    # its velocity row's input columns)
                    for i in range(nx):
                        c0 = 0
                        for r in range(nk):
                            if i == known[r]:
                                c0 = n + i
                            elif i == n + known[r]:
                                c0 = nx
                        for col in range(c0, nz):
                            dks[4, i, col] = h / 6.0 * (dks[0, i, col] + 2.0 * dks[1, i, col]
                                                        + 2.0 * dks[2, i, col] + dks[3, i, col])
                        if c0 == 0:
                            dks[4, i, i] += 1.0
                if not ok:
                    return False
                for i in range(nx):
                    xcur[i] = ks[4, i]
                if with_jac:
                    # Z <- Phi_x Z + Phi_u E_b, with Phi = dks[4]. A known joint's rows of Phi_x are those of
                    # a double integrator, [e_i + p e_{n+i}] and [e_{n+i}] (zero elsewhere, exactly): its
                    # position row gains p times its velocity row, its velocity row stays (the sums below,
                    # without their exact zeros). The free joints' rows first, from Z as it was.
                    for r in range(nf):
                        for i in (free[r], n + free[r]):
                            for c in range(ncols):
                                tmp[i, c] = 0.0
                            for j in range(nx):
                                phi = dks[4, i, j]
                                for c in range(ncols):
                                    tmp[i, c] += phi * Z[j, c]
                    for r in range(nk):
                        i = known[r]
                        p = dks[4, i, n + i]
                        for c in range(ncols):
                            Z[i, c] += p * Z[n + i, c]
                    for r in range(nf):
                        for i in (free[r], n + free[r]):
                            for c in range(ncols):
                                Z[i, c] = tmp[i, c]
                    for i in range(nx):
                        for c in range(n_u):
                            Z[i, nx + b * n_u + c] += dks[4, i, nx + c]
            sample += 1
            for i in range(nx):
                X[sample, i] = xcur[i]
                if not np.isfinite(xcur[i]):
                    return False
    return True


@jit
def step_states(kind, mode, params, free, known, inp, n, substeps, h, xs, us, which, A):
    """One sample of each state ``xs[i]``, ``i`` in ``which``, in place, with its Jacobian into ``A[i]`` (a filter
    bank's prediction, :mod:`underact_cli.core.estimation`).

    Parameters
    ----------
    xs : (count, 2n + d) the states; with ``d = n_u`` columns after the state, the input disturbance ``d``
        added to the input: ``[x, d] -> [f(x, u + d), d]``, of Jacobian ``[[A, B], [0, I]]`` (``d = 0``: ``x ->
        f(x, u)``, of Jacobian ``A``).
    us : (count, n_u) the input of each state, held over the sample.
    which : (k,) int, the states to step.
    A : (count, 2n + d, 2n + d) output, the Jacobians of the states stepped.

    Returns
    -------
    bool : False if a rollout failed (see :func:`rollout`).
    """
    nx = 2 * n
    n_u = us.shape[1]
    nd = xs.shape[1] - nx
    u = np.empty((1, n_u))
    X = np.empty((2, nx))
    Z = np.empty((nx, nx + n_u))
    for i in which:
        for c in range(n_u):
            u[0, c] = us[i, c] + xs[i, nx + c] if nd > 0 else us[i, c]
        if not rollout(kind, mode, params, free, known, inp, n, xs[i, :nx], u, np.int64(1), substeps, h,
                       np.bool_(True), X, Z):
            return False
        for r in range(nx):
            xs[i, r] = X[1, r]
            for c in range(nx + nd):
                A[i, r, c] = Z[r, c]  # the disturbance's columns: B, as the input's
        for r in range(nd):
            for c in range(nx + nd):
                A[i, nx + r, c] = 1.0 if c == nx + r else 0.0
    return True


@jit
def continuous(kind, mode, params, free, known, inp, n, x, u, xdot, fx, fu):
    """``x' = f_c(x, u)`` (eq. 1) and its exact Jacobians ``fx`` (2n, 2n), ``fu`` (2n, n_u)."""
    mats, vec, rhs, D = make_scratch(n, u.shape[0])
    ok = forward_dynamics(kind, mode, params, free, known, inp, n, x, u, np.bool_(True), mats, vec, rhs, D)  # typed
    fx[:, :] = 0.0
    fu[:, :] = 0.0
    for i in range(n):
        xdot[i] = x[n + i]
        xdot[n + i] = D[i, 0]
        fx[i, n + i] = 1.0
        for j in range(2 * n):
            fx[n + i, j] = D[i, 1 + j]
        for c in range(u.shape[0]):
            fu[n + i, c] = D[i, 1 + 2 * n + c]
    return ok


@jit
def inverse_dynamics(kind, params, n, x, qdd, tau, jx, mass):
    """``ID(q, q', q'') = M(q) q'' + c + g + d`` (all joints), its Jacobian ``jx = dID/dx`` (n, 2n) at
    fixed ``q''``, and ``mass = M(q)`` (n, n), which is ``dID/dq''``."""
    mats, vec, rhs, D = make_scratch(n, 1)
    _mass_bias(kind, params, n, x, mats, vec, 0)
    for i in range(n):
        D[i, 0] = qdd[i]
    _id_jacobians(kind, params, n, x, mats, vec, D, 0)
    for i in range(n):
        s = vec[BIAS, i]
        for j in range(n):
            s += mats[MASS, i, j] * qdd[j]
            mass[i, j] = mats[MASS, i, j]
            jx[i, j] = mats[JQ, i, j]
            jx[i, n + j] = mats[JQD, i, j]
        tau[i] = s


@jit
def gain_correction(R, x, x_ref, out):
    """``out = R (x - x_ref)`` (eq. 5, 19), each entry summed in index order.

    A plain sequential sum rather than BLAS, so that the exported C computes the same numbers.
    ``R`` is (p, 2n), ``x`` and ``x_ref`` (2n,), ``out`` (p,).
    """
    nx = x.shape[0]
    dx = np.empty(nx)
    for i in range(nx):
        dx[i] = x[i] - x_ref[i]
    for c in range(R.shape[0]):
        s = 0.0
        for i in range(nx):
            s += R[c, i] * dx[i]
        out[c] = s


@jit
def distance(a, b):
    """``||a - b||``, the squares summed in index order (as :func:`_residual`)."""
    norm2 = 0.0
    for i in range(a.shape[0]):
        d = a[i] - b[i]
        norm2 += d * d
    return np.sqrt(norm2)


@jit
def _residual(X, n_blocks, target, nx, e):
    """``e = X[n_blocks] - target`` (as a column) and ``||e||``."""
    norm2 = 0.0
    for i in range(nx):
        e[i, 0] = X[n_blocks, i] - target[i]
        norm2 += e[i, 0] * e[i, 0]
    return np.sqrt(norm2)


@jit
def regularized_solve(Z, c0, e, mu, out):
    """``out = S^T (S S^T + mu^2 I)^{-1} e`` (eq. 10, 15) with ``S = Z[:, c0:]``, by LDL^T.

    The compiled twin of :func:`underact_cli.core.pseudoinverse.regularized_solve`
    (tested against it). ``e`` is a column (p, 1); ``out`` has ``Z.shape[1] - c0`` entries.
    """
    p = Z.shape[0]
    nr = Z.shape[1] - c0
    SSt = np.empty((1, p, p))
    for i in range(p):
        for j in range(i + 1):
            s = 0.0
            for c in range(nr):
                s += Z[i, c0 + c] * Z[j, c0 + c]
            SSt[0, i, j] = s
            SSt[0, j, i] = s
        SSt[0, i, i] += mu * mu
    w = e.copy()
    ldl_inplace(SSt, 0, p)
    ldl_solve_inplace(SSt, 0, p, w, 0, 1)
    for c in range(nr):
        s = 0.0
        for i in range(p):
            s += Z[i, c0 + c] * w[i, 0]
        out[c] = s


@jit
def _damped_step(Z, e, r, mu, nx, r_out):
    """``r_out = r - S_mu^+ e`` (eq. 15) with ``S = Z[:, nx:]``."""
    n_blocks, n_u = r.shape
    step = np.empty(n_blocks * n_u)
    regularized_solve(Z, nx, e, mu, step)
    for b in range(n_blocks):
        for c in range(n_u):
            r_out[b, c] = r[b, c] - step[b * n_u + c]


@jit
def lm_solve(kind, mode, params, free, known, inp, n, x0, r, target, substeps, h, mu_io, adaptive,
             factor, max_steps, tol, lower, upper, X, Z, r_try, out):
    """Levenberg-Marquardt iterations (eq. 15) from ``r``, in place, within ``lower <= r[:, i] <= upper[i]``.

    Tries at most ``max_steps`` steps while ``||e|| > tol``. Each trial is rolled
    out with its sensitivities, so an accepted one (lower ``||e||``) brings the
    Jacobian at the new point with it (the states of a rollout do not depend on
    whether it computes sensitivities). After a failed trial an
    ``adaptive`` ``mu`` rises by ``factor`` and the step is retried from the
    Jacobian already at hand (Marquardt); a fixed ``mu`` ends the iterations.
    After a successful step an adaptive ``mu`` falls by ``factor``.
    ``mu_io[0]`` is the damping of the first trial on entry and of the next
    one on exit. ``out = [||e|| before, ||e|| after, trials]``. Returns False
    when the rollout from the entry ``r`` failed. Each trial is projected onto
    the bounds (a projected LM step; ``r`` on entry must lie within them).
    """
    nx = 2 * n
    n_blocks = r.shape[0]
    mu = mu_io[0]
    # typed, not literal, arguments: one compiled rollout serves every call (a literal would compile its own)
    one, jac = np.int64(1), np.bool_(True)
    if not rollout(kind, mode, params, free, known, inp, n, x0, r, one, substeps, h, jac, X, Z):
        return False
    e = np.empty((nx, 1))
    e_try = np.empty((nx, 1))
    X_try = np.empty_like(X)
    Z_try = np.empty_like(Z)
    res = _residual(X, n_blocks, target, nx, e)
    out[0] = res
    tried = 0
    while tried < max_steps and res > tol:
        _damped_step(Z, e, r, mu, nx, r_try)
        for b in range(n_blocks):
            for i in range(r.shape[1]):
                r_try[b, i] = min(max(r_try[b, i], lower[i]), upper[i])
        tried += 1
        ok = rollout(kind, mode, params, free, known, inp, n, x0, r_try, one, substeps, h, jac, X_try, Z_try)
        res_try = _residual(X_try, n_blocks, target, nx, e_try) if ok else np.inf
        if res_try < res:
            r[:, :] = r_try
            X[:, :] = X_try
            Z[:, :] = Z_try
            e[:, :] = e_try
            res = res_try
            if adaptive:
                mu /= factor
        elif adaptive:
            mu *= factor
        else:
            break
    mu_io[0] = mu
    out[1] = res
    out[2] = tried
    return True


@jit
def trajectory_sensitivities(A, B, cols, weights, n, scale, J_v, P):
    """The states' sensitivities to the inputs' values along a trajectory, ``P_{i+1} = A_i P_i + B_i (L_i kron I)``.

    Parameters
    ----------
    A : (N, 2n, 2n), B : (N, 2n, n_u) the samples' step Jacobians.
    cols, weights : (N, 2) the values each sample's input is made of and their weights (a weight of 0: none).
    n : joints. scale : factor of the velocity rows.
    J_v : (N n, m n_u) output, ``scale`` times the velocities' rows of ``P_{i+1}`` for every sample i.
    P : (2n, m n_u) output, ``P_N`` (zero on entry).
    """
    N, nx, n_u = A.shape[0], A.shape[1], B.shape[2]
    size = P.shape[1]
    tmp = np.zeros((nx, size))
    for i in range(N):
        for r in range(nx):
            for c in range(size):
                acc = 0.0
                for j in range(nx):
                    acc += A[i, r, j] * P[j, c]
                tmp[r, c] = acc
        for r in range(nx):
            for c in range(size):
                P[r, c] = tmp[r, c]
            for q in range(2):
                w = weights[i, q]
                if w != 0.0:
                    for e in range(n_u):
                        P[r, cols[i, q] * n_u + e] += w * B[i, r, e]
        for r in range(n):
            for c in range(size):
                J_v[i * n + r, c] = scale * P[n + r, c]
