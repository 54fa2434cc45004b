"""A whole closed-loop run in one compiled call: the plant, its sensing and actuation, and FF, EL or NO.

:func:`closed_loop` does what :func:`~underact_cli.core.simulation.simulate` does with
:class:`~underact_cli.core.lab.PlantRun` and a controller of the paper (``ff``, ``el``, ``el_initial``, ``no``
without a time budget), sample by sample in the same order and with the same kernels: the numbers are those
of the Python loop to the last bit (tests compare the two on points of every shipped sweep). Only NO's
``compute_time`` differs: here it is the compiled sample's own time, read from the monotonic clock
(:mod:`.clock`) around it.

What it covers: the ideal sampled loop of paper section VI; measurement noise, encoders, the velocity
estimates, measurement and input delays, the motor's lag, gain and responsiveness, torque noise, pushes and the
input limits.
It is compiled per model structure (:mod:`.sized_kernels`), from this source; a pushed plant, whose passive
joints have inputs of their own, steps with :func:`plant_rollout`, in a module of its own the same structure
with those inputs. What keeps the Python loop (:func:`~underact_cli.core.simulation.simulate` decides):
models on the general kernels, delay compensation, NO with a time budget, and controllers without a
compiled form (NMPC).

Codes: controllers :data:`FF`, :data:`EL`, :data:`EL_INITIAL`, :data:`NO`; velocity estimates
:data:`EXACT`, :data:`DIFFERENCE`, :data:`FILTERED`; why a run stopped (``info[REASON]``) :data:`NONE`,
:data:`NON_FINITE`, :data:`BEYOND_BOUND`, :data:`ROLLOUT_FAILED`.
"""

from __future__ import annotations

import numpy as np

from .clock import monotonic
from .kernels import TORQUE, gain_correction, jit, rollout
from .shrinking_horizon import AFTER, BEFORE, PASSED, STEPS, no_sample

FF, EL, EL_INITIAL, NO = 0, 1, 2, 3
EXACT, DIFFERENCE, FILTERED = 0, 1, 2
NONE, NON_FINITE, BEYOND_BOUND, ROLLOUT_FAILED = 0, 1, 2, 3
#: Layout of ``info``: the sample at which the run diverged (-1), why (see above), the coordinate beyond
#: its bound, the samples whose input the controller clipped.
DIVERGED_AT, REASON, WORST, CLIPPED = 0, 1, 2, 3
#: Columns of ``no_stats``: LM steps, residuals before and after, compute time [s], horizon, starts passed over.
ITERATIONS, RESIDUAL_BEFORE, RESIDUAL_AFTER, COMPUTE_TIME, HORIZON, FALLBACKS = 0, 1, 2, 3, 4, 5
#: The plant's rollout: the model's own, or in a pushed plant's module the one whose inputs after the
#: actuators' are the forces on the passive joints (``plant_inp``).
plant_rollout = rollout


@jit
def _measure(k, source, noise, position_step, velocity, alpha, T_S, measured_q, estimate, y):
    """``y`` = what the controller measures at sample ``k`` from the plant state ``source`` (as
    :meth:`~underact_cli.core.lab.PlantRun.measure`); ``measured_q`` (n + 1: the last positions, then whether
    they exist) and ``estimate`` (n) carry the velocity estimate's state."""
    nx = y.shape[0]
    half = nx // 2
    for i in range(nx):
        y[i] = source[i] + noise[k, i]
    if position_step.shape[0] > 0:  # encoders: the nearest whole count (round half to even, as numpy)
        for i in range(half):
            y[i] = position_step[i] * np.rint(y[i] / position_step[i])
    if velocity != EXACT:
        for i in range(half):
            difference = (y[i] - measured_q[i]) / T_S if measured_q[half] > 0.0 else 0.0
            if velocity == FILTERED:
                difference = estimate[i] + alpha * (difference - estimate[i])
            measured_q[i] = y[i]
            estimate[i] = difference
            y[half + i] = difference + noise[k, half + i]
        measured_q[half] = 1.0


@jit
def within(u, lower, upper):
    """``u`` clipped to ``[lower, upper]`` in place (as ``np.clip``); whether that changed it (a NaN counts)."""
    changed = False
    for c in range(u.shape[0]):
        v = u[c]
        w = v
        if w < lower[c]:
            w = lower[c]
        if w > upper[c]:
            w = upper[c]
        if not w == v:
            changed = True
        u[c] = w
    return changed


@jit
def _applied(k, commands, gain, responsiveness, lagged, lag_means, lag_ends, input_cells, torque_noise, lower,
             upper, motor, responded, out):
    """The input the actuators apply in each grid cell of sample ``k`` (as
    :meth:`~underact_cli.core.lab.PlantRun._applied`); ``motor`` (n_u) is the lag's output and ``responded`` (n_u)
    the responsiveness filter's, carried on."""
    cells, width = out.shape
    whole = input_cells // cells
    part = input_cells - whole * cells
    goal = np.empty(width)
    for segment in range(2):
        first, last = (0, part) if segment == 0 else (part, cells)
        sent = k - whole - 1 + segment
        if first == last:
            continue
        for c in range(width):
            goal[c] = gain * commands[sent, c] if sent >= 0 else 0.0
        for c in range(width):
            if lagged:  # the lag's exact mean output over each cell
                difference = motor[c] - goal[c]
                for j in range(last - first):
                    out[first + j, c] = goal[c] + lag_means[j] * difference
                motor[c] = goal[c] + lag_ends[last - first] * difference
            else:
                for j in range(first, last):
                    out[j, c] = goal[c]
    if responsiveness != 1.0:  # each cell u_last + r (u - u_last)
        for j in range(cells):
            for c in range(width):
                responded[c] = responded[c] + responsiveness * (out[j, c] - responded[c])
                out[j, c] = responded[c]
    if torque_noise.shape[0] > 0:
        for j in range(cells):
            for c in range(width):
                out[j, c] += torque_noise[k, c]
    for j in range(cells):
        within(out[j], lower, upper)


@jit
def _pushed(k, applied, forces, active, passive, torque, out):
    """``out`` (cells, n_u + passive) = the applied inputs of sample ``k`` and the pushes' forces of its cells
    (as the end of :meth:`~underact_cli.core.lab.PlantRun._applied`): on the active joints added to their
    torques (``torque``), on the passive ones as inputs of their own."""
    cells, n_u = applied.shape
    for j in range(cells):
        row = k * cells + j
        for c in range(n_u):
            out[j, c] = applied[j, c] + forces[row, active[c]] if torque else applied[j, c]
        for p in range(passive.shape[0]):
            out[j, n_u + p] = forces[row, passive[p]]


@jit
def diverged(x, x_hat, bound, info, err):
    """Whether the state ``x`` has diverged from ``x_hat``: a non-finite value, or a position error beyond its
    coordinate's ``bound`` (the Python loop's check too); why in ``info[REASON]``, the coordinate furthest beyond
    its bound in ``info[WORST]`` and its error in ``err[0]``."""
    total = 0.0
    for i in range(x.shape[0]):
        total += x[i]
    if not np.isfinite(total):
        info[REASON] = NON_FINITE
        return True
    worst, largest = 0, -1.0
    for i in range(bound.shape[0]):
        excess = abs(x[i] - x_hat[i]) / bound[i]
        if np.isnan(excess):  # numpy's argmax: the first NaN
            worst, largest = i, excess
            break
        if excess > largest or i == 0:
            worst, largest = i, excess
    if largest <= 1.0:  # False for a NaN, as in numpy
        return False
    info[REASON], info[WORST] = BEYOND_BOUND, worst
    err[0] = abs(x[worst] - x_hat[worst])
    return True


@jit
def _no_next(kind, mode, params, free, known, inp, n, substeps, h, k, y, u_last, predict, u_samples, x_hat, gains,
             m_S, lower, upper, guarded, mu, adaptive, factor, max_steps, tol, solutions, no_stats, pending):
    """NO's input of sample ``k`` into ``pending``, its statistics into ``no_stats[k]`` and its solution into
    ``solutions[k % 2]`` (as :meth:`~underact_cli.core.controllers.ShrinkingHorizonNO._next`); False if the
    prediction's rollout failed."""
    j, i = k // m_S, k % m_S
    end = (j + 1) * m_S
    H = end - k
    r_out = solutions[k % 2, :H]
    stats = np.empty(4)
    t0 = monotonic()
    ok = no_sample(kind, mode, params, free, known, inp, n, substeps, h, y, u_last, predict, u_samples[k:end],
                   gains[j, :gains.shape[1] if i == 0 else 0], x_hat[k], solutions[(k + 1) % 2, :H + 1], x_hat[end],
                   guarded, mu, adaptive, factor, max_steps, tol, lower, upper, r_out, stats)
    elapsed = monotonic() - t0
    if not ok:
        return False
    no_stats[k, ITERATIONS], no_stats[k, RESIDUAL_BEFORE] = stats[STEPS], stats[BEFORE]
    no_stats[k, RESIDUAL_AFTER], no_stats[k, COMPUTE_TIME] = stats[AFTER], elapsed
    no_stats[k, HORIZON], no_stats[k, FALLBACKS] = H, stats[PASSED]
    for c in range(pending.shape[0]):
        pending[c] = r_out[0, c]
    return True


@jit
def closed_loop(kind, mode, params, free, known, inp, n, substeps, h, plant_params, plant_substeps, plant_h,
                controller, u_samples, x_hat, gains, m_S, initial_gain, samples_per_T, plan_lower, plan_upper,
                guarded, mu, adaptive, factor, max_steps, tol, x0, noise, plant_lower, plant_upper,
                position_step, velocity, alpha, T_S, measurement_cells, input_cells, ideal, gain, responsiveness,
                lagged, lag_means, lag_ends, torque_noise, plant_inp, forces, active, passive, bound, X, Y, U,
                no_stats, info, err):
    """One closed-loop run of ``N = a m m_S`` samples (as :func:`~underact_cli.core.simulation.simulate`).

    Parameters
    ----------
    kind, mode, params, free, known, inp, n, substeps, h
        The controller's model (:mod:`underact_cli.core.kernels`), its RK4 steps per sample and their length [s].
    plant_params, plant_substeps, plant_h
        The plant's parameters (the same structure), its RK4 steps per sample and their length [s].
    controller : int
        ``FF``, ``EL``, ``EL_INITIAL`` or ``NO``.
    u_samples : (N, n_u) ``u_hat`` at the samples; x_hat : (N + 1, 2n) the plan's states.
    gains : (a m, m_S n_u, 2n) the sub-intervals' ``R_j``; m_S : samples per sub-interval.
    initial_gain : (m n_u, 2n) the one-shot gain of eq. (4)-(9) (``EL_INITIAL``); samples_per_T : ``a m_S``.
    plan_lower, plan_upper : (n_u,) the plan's actuator limits, at which EL's input saturates.
    guarded, mu, adaptive, factor, max_steps, tol
        NO's settings (:func:`~underact_cli.core.shrinking_horizon.no_sample`).
    x0 : (2n,) the plant's initial state; noise : (N + 1, 2n) the measurement noise.
    plant_lower, plant_upper : (n_u,) the actuators' limits.
    position_step : (n,) the encoders' quantum, or (0,) for none.
    velocity, alpha, T_S : the velocity estimate (``EXACT``, ``DIFFERENCE``, ``FILTERED``), its low-pass factor,
        the sample time [s].
    measurement_cells, input_cells : the delays in cells of the plant's grid.
    ideal : bool, every command applied at once and as it is, no delayed view: a sample is one plant step.
    gain, responsiveness, lagged, lag_means, lag_ends : the motor's gain, its responsiveness, whether it lags,
        the lag's mean in each cell and its memory after j cells (:class:`~underact_cli.core.lab.PlantRun`).
    torque_noise : (N, n_u) noise on the applied input, or (0, n_u) for none.
    plant_inp : (n,) the plant's input index per joint (see :mod:`.kernels`): the model's ``inp``, or for a
        pushed plant its passive joints' forces after the actuators' inputs.
    forces : (N plant_substeps, n) the pushes' mean force per cell and joint [N m; N], or (0, n) for none.
    active, passive : the active and the passive joints.
    bound : (n,) the divergence bound per coordinate [rad; m].
    X, Y : (N + 1, 2n) outputs, the plant's states and the measurements (NaN-filled on entry).
    U : (N, n_u) output, the applied inputs (NaN-filled on entry).
    no_stats : (N, 6) output, NO's statistics per sample (see ``ITERATIONS``...; NaN-filled on entry).
    info : (4,) int output (see ``DIVERGED_AT``...); err : (1,) output, the worst coordinate's error.
    """
    N, n_u = U.shape
    nx = 2 * n
    cells = plant_substeps
    for i in range(nx):
        X[0, i] = x0[i]
    grid = np.empty((1 if ideal else N * cells + 1, nx))  # the plant's state on its grid (delays, lag)
    for i in range(nx):
        grid[0, i] = x0[i]
    step_states = np.empty((2, nx))
    Z = np.empty((1, 1))
    commands = np.zeros((N, n_u))
    held = np.empty((1, n_u))
    applied = np.empty((cells, n_u))
    forced = np.empty((cells if forces.shape[0] > 0 else 0, n_u + passive.shape[0]))  # with the pushes
    motor = np.zeros(n_u)
    responded = np.zeros(n_u)
    measured_q = np.zeros(n + 1)
    estimate = np.zeros(n)
    correction = np.zeros(max(gains.shape[1], initial_gain.shape[0]))
    u = np.empty(n_u)
    pending = np.empty(n_u)
    solutions = np.empty((2, m_S, n_u))  # NO's solutions of this sample and of the one before
    start = np.empty(nx)
    info[DIVERGED_AT], info[REASON], info[WORST], info[CLIPPED] = -1, NONE, 0, 0
    for k in range(N):
        _measure(k, X[k] if ideal else grid[max(k * cells - measurement_cells, 0)], noise, position_step,
                 velocity, alpha, T_S, measured_q, estimate, Y[k])
        failed = False
        if controller == FF:
            for c in range(n_u):
                u[c] = u_samples[k, c]
        elif controller == EL:
            j, i = k // m_S, k % m_S
            if i == 0:  # eq. (5): r(x_k) = u_hat_k + R_j (x_k - x_hat_k)
                gain_correction(gains[j], Y[k], x_hat[k], correction)
            for c in range(n_u):
                u[c] = u_samples[k, c] + correction[i * n_u + c]
            if within(u, plan_lower, plan_upper):
                info[CLIPPED] += 1
        elif controller == EL_INITIAL:
            if k == 0:  # eq. (4)-(9), once
                gain_correction(initial_gain, Y[0], x_hat[0], correction)
            b = k // samples_per_T
            corrected = b * n_u < initial_gain.shape[0]  # the correction spans the motion, not a hold after it
            for c in range(n_u):
                u[c] = u_samples[k, c] + correction[b * n_u + c] if corrected else u_samples[k, c]
            if within(u, plan_lower, plan_upper):
                info[CLIPPED] += 1
        else:  # NO: u_k was computed during the sample before, from the prediction (section V-B)
            if k == 0:
                failed = not _no_next(kind, mode, params, free, known, inp, n, substeps, h, np.int64(0), Y[0],
                                      u_samples[0], np.bool_(False), u_samples, x_hat, gains, m_S, plan_lower,
                                      plan_upper, guarded, mu, adaptive, factor, max_steps, tol, solutions, no_stats,
                                      pending)
            if not failed:
                for c in range(n_u):
                    u[c] = pending[c]
                if k + 1 < N:
                    failed = not _no_next(kind, mode, params, free, known, inp, n, substeps, h, k + 1, Y[k], u,
                                          np.bool_(True), u_samples, x_hat, gains, m_S, plan_lower, plan_upper, guarded,
                                          mu, adaptive, factor, max_steps, tol, solutions, no_stats, pending)
        if failed:
            info[REASON] = ROLLOUT_FAILED
        else:
            for c in range(n_u):
                U[k, c] = u[c]
            within(U[k], plant_lower, plant_upper)
            for c in range(n_u):
                commands[k, c] = U[k, c]
                held[0, c] = U[k, c]
            if ideal:
                ok = rollout(kind, mode, plant_params, free, known, inp, n, X[k], held, np.int64(1), plant_substeps,
                             plant_h, np.bool_(False), step_states, Z)
                if ok:
                    for i in range(nx):
                        X[k + 1, i] = step_states[1, i]
            else:
                _applied(k, commands, gain, responsiveness, lagged, lag_means, lag_ends, input_cells, torque_noise,
                         plant_lower, plant_upper, motor, responded, applied)
                if forces.shape[0] > 0:
                    _pushed(k, applied, forces, active, passive, mode == TORQUE, forced)
                for i in range(nx):
                    start[i] = grid[k * cells, i]
                ok = plant_rollout(kind, mode, plant_params, free, known, plant_inp, n, start,
                                   forced if forces.shape[0] > 0 else applied, np.int64(1), np.int64(1), plant_h,
                                   np.bool_(False), grid[k * cells:(k + 1) * cells + 1], Z)
                if ok:
                    for i in range(nx):
                        X[k + 1, i] = grid[(k + 1) * cells, i]
            if not ok:
                info[REASON] = ROLLOUT_FAILED
        if info[REASON] != NONE or diverged(X[k + 1], x_hat[k + 1], bound, info, err):
            info[DIVERGED_AT] = k + 1
            for i in range(nx):
                X[k + 1, i] = np.nan
            return
    _measure(N, X[N] if ideal else grid[max(N * cells - measurement_cells, 0)], noise, position_step, velocity,
             alpha, T_S, measured_q, estimate, Y[N])
