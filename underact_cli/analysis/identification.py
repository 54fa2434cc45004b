"""``underact identify``: a planar arm's parameters fitted to its recordings, and both models judged on them.

The recordings are filtered and differentiated (:mod:`~underact_cli.core.signals`), the inverse dynamics is
written linear in the parameters (:func:`~underact_cli.core.identification.regressor`) and fitted within
physical bounds (:func:`~underact_cli.core.identification.fit`). Each model, the prior (the ``--robot``
config's) and the identified one, is then judged on the training and on the held-out recordings by the RMS of
its torque error, per joint and over every sample of every joint, and by how far it drifts replayed open loop
from measured states under the measured torques (the median over windows, every ``every`` seconds, after each
horizon).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..core.identification import (
    BaseParameters,
    IdentificationResult,
    arm_with_parameters,
    fit,
    parameter_names,
    physical_parameters,
    regression,
    replay_error,
    stacked,
    structural_base,
    unexcited,
)
from ..core.models import PlanarArm
from ..core.signals import Derivatives, FilterSettings
from ..errors import IdentificationError, RecordingError
from ..storage.recordings import Recording

Array = NDArray[np.float64]


@dataclass(frozen=True)
class IdentifySettings:
    """How ``underact identify`` fits and judges.

    Attributes
    ----------
    filter : FilterSettings
        The zero-phase low-pass of positions and torques, and the time trimmed at each end.
    fixed : frozenset of str
        Parameters (:func:`~underact_cli.core.identification.parameter_names`) held at the prior's values.
    horizons : tuple of float
        Open-loop replay horizons [s].
    every : float
        Time between the starts of two replay windows [s].
    """

    filter: FilterSettings = FilterSettings()
    fixed: frozenset[str] = frozenset()
    horizons: tuple[float, ...] = (0.1, 0.5, 1.0)
    every: float = 0.5


@dataclass(frozen=True)
class Prepared:
    """A recording filtered, differentiated and turned into its regression (``tau = Y p``)."""

    source: str
    signals: Derivatives
    Y: Array
    tau: Array


def prepare(recording: Recording, arm: PlanarArm, settings: FilterSettings) -> Prepared:
    """``recording`` filtered and its regression under ``arm``'s lengths and smoothing.

    Raises
    ------
    RecordingError
        Naming the file: a filter it is too short for, a cutoff beyond its Nyquist frequency.
    """
    if recording.q.shape[1] != arm.n:
        raise RecordingError(f"{recording.source}: {recording.q.shape[1]} joints, the robot has {arm.n}")
    try:
        r = regression(arm, recording.t, recording.q, recording.tau, settings)
    except ValueError as exc:
        raise RecordingError(f"{recording.source}: {exc}") from None
    return Prepared(recording.source, r.signals, r.Y, r.tau)


@dataclass(frozen=True)
class Evaluation:
    """How well a model predicts a set of recordings.

    Attributes
    ----------
    torque_rms : float
        RMS of the torque error over every sample of every joint [N m].
    per_joint : ndarray, shape (n,)
        Per joint [N m].
    replay : dict of float to float
        Horizon [s] -> median over the windows of the largest joint's angle error replayed open loop [rad].
    """

    torque_rms: float
    per_joint: Array
    replay: dict[float, float]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``torque_rms``, ``per_joint`` [N m], ``replay_deg`` (horizon in s -> deg)."""
        return {"torque_rms": self.torque_rms, "per_joint": [float(v) for v in self.per_joint],
                "replay_deg": {f"{h:g}": float(np.degrees(v)) for h, v in self.replay.items()}}


def evaluate(arm: PlanarArm, recordings: list[Prepared], settings: IdentifySettings) -> Evaluation:
    """The torque error and the open-loop drift of ``arm`` on ``recordings`` (see the module docstring)."""
    p = physical_parameters(arm)
    residual = np.concatenate([r.tau - r.Y @ p for r in recordings])
    windows = [replay_error(arm, r.signals.t, r.signals.q, r.signals.qd, r.signals.tau, settings.horizons,
                            settings.every) for r in recordings]
    replay = {h: float(np.median(np.concatenate([w[h] for w in windows]))) if any(len(w[h]) for w in windows)
              else float("nan") for h in settings.horizons}
    return Evaluation(float(np.sqrt(np.mean(residual**2))), np.sqrt(np.mean(residual**2, axis=0)), replay)


@dataclass(frozen=True)
class Unidentifiable:
    """A parameter the torques cannot give on its own: ``unseen`` (it moves nothing) or ``combined`` (seen only
    in the base parameter ``within``)."""

    name: str
    reason: str
    within: str = ""


@dataclass
class IdentifyReport:
    """What ``underact identify`` found (:func:`identify`); :meth:`to_dict` is its JSON."""

    train_sources: list[str]
    holdout_sources: list[str]
    settings: IdentifySettings
    prior: PlanarArm
    identified: PlanarArm
    result: IdentificationResult
    structural: BaseParameters
    unidentifiable: list[Unidentifiable]
    train: dict[str, Evaluation]  # "identified", "prior"
    holdout: dict[str, Evaluation] = field(default_factory=dict)
    recordings: list[Prepared] = field(default_factory=list)  # the training recordings, then the held-out

    @property
    def names(self) -> list[str]:
        return parameter_names(self.prior)

    def status(self, name: str) -> str:
        """``fixed``, ``unseen``, ``combined`` or ``fitted``."""
        if name in self.settings.fixed:
            return "fixed"
        return next((u.reason for u in self.unidentifiable if u.name == name), "fitted")

    def to_dict(self) -> dict[str, Any]:
        f = self.settings.filter
        prior, identified = physical_parameters(self.prior), self.result.parameters

        def sets(model: str) -> dict[str, Any]:
            return {"train": self.train[model].to_dict(), "holdout": self.holdout[model].to_dict()
                    if self.holdout else None}

        ours = sets("identified")
        return {
            "recordings": {"train": self.train_sources, "holdout": self.holdout_sources},
            "filter": {"order": f.order, "cutoff_hz": f.cutoff, "trim_s": f.trim},
            "train": ours["train"], "holdout": ours["holdout"], "prior": sets("prior"),
            "parameters": {name: {"identified": float(a), "prior": float(b), "status": self.status(name)}
                           for name, a, b in zip(self.names, identified, prior)},
            "base_parameters": [{"name": n, "value": float(v), "standard_error": float(e)} for n, v, e in
                                zip(self.result.base.names, self.result.base_values, self.result.standard_errors)],
            "unidentifiable": [{"name": u.name, "reason": u.reason, "within": u.within} for u in self.unidentifiable],
            "condition": self.result.condition, "residual_rms": self.result.residual_rms,
        }


def identify(train: list[Recording], holdout: list[Recording], prior: PlanarArm,
             settings: IdentifySettings = IdentifySettings()) -> IdentifyReport:
    """Fit ``prior``'s parameters to ``train`` and judge both models on ``train`` and ``holdout``.

    Raises
    ------
    RecordingError
        A recording the filter cannot take, or of another number of joints.
    IdentificationError
        An unknown fixed parameter; recordings that leave a base parameter unexcited; a fit that is not a
        physical arm.
    """
    names = parameter_names(prior)
    unknown = sorted(set(settings.fixed) - set(names))
    if unknown:
        raise IdentificationError(f"--fix: no parameter {unknown[0]!r}; the parameters: {', '.join(names)}")
    ready = [prepare(r, prior, settings.filter) for r in train]
    held = [prepare(r, prior, settings.filter) for r in holdout]
    free = np.array([name not in settings.fixed for name in names])
    structural = structural_base(prior, names, free)
    Y = np.concatenate([stacked(r.Y) for r in ready])
    tau = np.concatenate([r.tau.ravel() for r in ready])
    lost = unexcited(Y[:, free], structural)
    if lost:
        raise IdentificationError(f"{', '.join(r.source for r in ready)}: the recordings do not excite "
                                  f"{'; '.join(lost)}: record a motion that moves it, or hold it with --fix")
    result = fit(prior, Y, tau, set(settings.fixed), base=structural)
    identified = physical_arm(prior, result.parameters)
    report = IdentifyReport([r.source for r in ready], [r.source for r in held], settings, prior, identified, result,
                            structural, _unidentifiable(structural, [n for n, f in zip(names, free) if f]),
                            {"identified": evaluate(identified, ready, settings),
                             "prior": evaluate(prior, ready, settings)}, recordings=ready + held)
    if held:
        report.holdout = {"identified": evaluate(identified, held, settings), "prior": evaluate(prior, held, settings)}
    return report


def physical_arm(prior: PlanarArm, p: Array) -> PlanarArm:
    """``prior`` with the parameters ``p``, checked to be an arm a robot config can state: each link's centre
    of mass on the link, its inertia about it not negative.

    Raises
    ------
    IdentificationError
        Naming the link and the parameters to hold.
    """
    try:
        arm = arm_with_parameters(prior, p)
    except ValueError as exc:
        raise IdentificationError(f"the fit is not a physical arm: {exc}; hold it with --fix") from None
    for i, link in enumerate(arm.links, start=1):
        if link.inertia < 0:
            raise IdentificationError(
                f"the fit is not a physical arm: link {i}'s inertia about its centre of mass, joint_inertia_{i} - "
                f"mass_{i} r^2, is {link.inertia:.3g} kg m^2; hold mass_{i} (weighed) or joint_inertia_{i} with --fix")
        if not 0 <= link.com <= link.length:
            raise IdentificationError(
                f"the fit is not a physical arm: link {i}'s centre of mass lies {link.com:.3g} m from its joint, "
                f"off the link of {link.length:g} m; hold mass_{i} (weighed) or first_moment_{i} with --fix")
    return arm


def _unidentifiable(structural: BaseParameters, free_names: list[str]) -> list[Unidentifiable]:
    """The free parameters that are no base parameter of their own: those that move nothing, and those seen
    only within another's combination."""
    out = [Unidentifiable(free_names[i], "unseen") for i in structural.unseen]
    independent = set(structural.independent.tolist())
    for j, name in enumerate(free_names):
        if j in independent or j in structural.unseen:
            continue
        within = next((label for b, label in enumerate(structural.names) if structural.combination[b, j] != 0.0),
                      "")
        out.append(Unidentifiable(name, "combined", within))
    return out


__all__ = ["Evaluation", "IdentifyReport", "IdentifySettings", "Prepared", "Unidentifiable",
           "evaluate", "identify", "physical_arm", "prepare"]
