"""Recorded signals made ready for identification: a zero-phase low-pass and the derivatives of positions.

A recording is first put on a uniform grid of its median sample interval (a real-time loop's late samples,
0.1 % of a benchmark recording's, interpolated linearly); its positions are then filtered forwards and
backwards with a Butterworth low-pass (no phase lag, the filter's order doubled in effect), differentiated
twice by central differences, and its torques filtered the same way, so that positions, velocities,
accelerations and torques carry the same filter; the ends, where the filter starts from rest, are cut off.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.signal import butter, sosfiltfilt

Array = NDArray[np.float64]

@dataclass(frozen=True)
class FilterSettings:
    """How recordings are filtered.

    Attributes
    ----------
    order : int
        Order of the Butterworth low-pass (applied forwards and backwards).
    cutoff : float
        Its cutoff frequency [Hz]: of the regression (the regressor's columns and the torques, see
        :attr:`parallel`), or of the signals.
    trim : float
        Time cut off at either end of a recording after filtering [s].
    parallel : bool
        Filter the regression, not only the signals: positions and torques are low-passed at
        :attr:`signal_cutoff` and differentiated, the regressor computed from them, and then its columns and the
        torques low-passed at :attr:`cutoff` alike (parallel filtering). The inverse dynamics is nonlinear in
        the velocities (dry friction turns its sign at each reversal), and a low-pass of its torque is not the
        torque of low-passed motion: filtering both sides of the linear regression keeps them equal. Without
        it, positions and torques are low-passed at :attr:`cutoff` and the regressor is of those.
    signal_cutoff : float
        With :attr:`parallel`, the low-pass of positions and torques before differentiation [Hz].
    """

    order: int = 3
    cutoff: float = 5.0
    trim: float = 0.1
    parallel: bool = True
    signal_cutoff: float = 20.0


@dataclass(frozen=True)
class Derivatives:
    """A recording filtered and differentiated (:func:`derivatives`).

    Attributes
    ----------
    t : ndarray, shape (N,)
        Times [s].
    q, qd, qdd : ndarray, shape (N, n)
        Positions [rad], velocities [rad/s], accelerations [rad/s^2].
    tau : ndarray, shape (N, n)
        Torques [N m].
    """

    t: Array
    q: Array
    qd: Array
    qdd: Array
    tau: Array


def sample_interval(t: Array) -> float:
    """The median sample interval of increasing times [s].

    Raises
    ------
    ValueError
        Where there are fewer than two samples or the times do not increase (naming the first sample that
        does not).
    """
    steps = np.diff(np.asarray(t, dtype=float))
    if steps.size == 0:
        raise ValueError("time: fewer than two samples")
    back = np.flatnonzero(steps <= 0)
    if back.size:
        raise ValueError(f"time: runs back or stands still at sample {back[0] + 1} "
                         f"({t[back[0]]:.6g} s then {t[back[0] + 1]:.6g} s)")
    return float(np.median(steps))


def uniform(t: Array, x: Array, dt: float) -> tuple[Array, Array]:
    """``x`` (N, n) at the increasing times ``t`` linearly interpolated onto the grid ``t[0] + k dt`` within
    ``t``: the grid (M,) and the values (M, n)."""
    grid = t[0] + dt * np.arange(int(np.floor((t[-1] - t[0]) / dt * (1 + 1e-12))) + 1)
    return grid, np.column_stack([np.interp(grid, t, column) for column in np.asarray(x).T])


def lowpass(x: Array, dt: float, settings: FilterSettings) -> Array:
    """``x`` (N, ...) filtered by the zero-phase Butterworth low-pass of ``settings`` along its first axis.

    Raises
    ------
    ValueError
        Where the cutoff is not below the Nyquist frequency ``1 / (2 dt)``, or the record is too short for
        the filter.
    """
    nyquist = 0.5 / dt
    if not 0 < settings.cutoff < nyquist:
        raise ValueError(f"cutoff: {settings.cutoff:g} Hz is not between 0 and the Nyquist frequency "
                         f"{nyquist:g} Hz of the recording")
    sos = butter(settings.order, settings.cutoff / nyquist, output="sos")
    if len(x) < shortest(settings):
        raise ValueError(f"time: {len(x)} samples are too few for an order-{settings.order} filter "
                         f"(at least {shortest(settings)} needed)")
    return sosfiltfilt(sos, x, axis=0)


def shortest(settings: FilterSettings) -> int:
    """The fewest samples the low-pass of ``settings`` takes (more than ``sosfiltfilt``'s default padding)."""
    sections = (settings.order + 1) // 2
    return 3 * (2 * sections + 1) + 1


def derivatives(t: Array, q: Array, tau: Array, settings: FilterSettings = FilterSettings()) -> Derivatives:
    """Filtered positions, their first and second derivatives and the filtered torques of one recording, all
    low-passed at ``settings.cutoff`` (the signals' own filter: :class:`FilterSettings`'s ``parallel`` is not
    applied here).

    Parameters
    ----------
    t : ndarray, shape (N,)
        Increasing times [s], put on the grid of their median interval.
    q, tau : ndarray, shape (N, n)
        Positions [rad] and torques [N m].
    settings : FilterSettings
        The low-pass and the time trimmed at each end.

    Returns
    -------
    Derivatives

    Raises
    ------
    ValueError
        For times that do not increase, a cutoff at or beyond the Nyquist frequency, or a record too short
        for the filter and the trim.
    """
    t = np.asarray(t, dtype=float)
    dt = sample_interval(t)
    grid, q_u = uniform(t, np.asarray(q, dtype=float), dt)
    tau_u = uniform(t, np.asarray(tau, dtype=float), dt)[1]
    t, q_f, tau_f = grid, lowpass(q_u, dt, settings), lowpass(tau_u, dt, settings)
    qd = np.gradient(q_f, dt, axis=0)
    qdd = np.gradient(qd, dt, axis=0)
    keep = trimmed(t, settings.trim)
    return Derivatives(t[keep], q_f[keep], qd[keep], qdd[keep], tau_f[keep])


def trimmed(t: Array, trim: float) -> NDArray[np.bool_]:
    """The samples of the times ``t`` (N,) at least ``trim`` seconds from either end.

    Raises
    ------
    ValueError
        Where fewer than two are.
    """
    keep = (t >= t[0] + trim) & (t <= t[-1] - trim)
    if keep.sum() < 2:
        raise ValueError(f"time: {t[-1] - t[0]:.3g} s of recording leave nothing after trimming {trim:g} s at each "
                         "end")
    return keep
