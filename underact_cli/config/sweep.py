"""Sweep files: their schema, their points, and loading them with every point validated.

A sweep file names a base experiment config, the controllers to run, fixed
overrides, grid axes over any dotted config key (explicit values, ``linspace``
or ``logspace``), seeded random samples (uniform, normal, log-uniform) for
Monte Carlo, and a success criterion. Its points are the product of the grid
and the random samples; every point is one set of overrides on the base config.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import Field, PositiveFloat, PositiveInt, ValidationError, field_validator, model_validator

from ..errors import ConfigError
from ..schema import Strict, dotted_keys
from .controllers import ControllerName
from .experiment import ExperimentConfig, checked_name, once_each, validate_config
from .yaml_input import apply_override, read_yaml, resolve_key, split_override, validation_message


# -- sweep files -----------------------------------------------------------------
class Range(Strict):
    """``num`` values from ``start`` to ``stop`` (both included)."""

    start: float = Field(description="first value")
    stop: float = Field(description="last value")
    num: PositiveInt = Field(description="number of values")


class Axis(Strict):
    """One grid axis: a dotted config key and its values (exactly one way of giving them)."""

    key: str = Field(description="a dotted config key, e.g. perturbations.initial_error.1")
    values: list[Any] | None = Field(None, description="the values, as listed")
    linspace: Range | None = Field(None, description="evenly spaced values")
    logspace: Range | None = Field(None, description="start and stop are the values (> 0), spaced evenly in log")
    set: list[str] = Field(default_factory=list, description="combine: each only: overrides of this axis's points "
                                                             "alone (e.g. the velocity estimate its cutoff needs)")
    repeat: PositiveInt = Field(1, description="combine: each only: runs of every value, repeat_key set to 0, 1, "
                                               "... (noise drawn anew); in a robustness score a value passes where "
                                               "more than half of its runs succeed")
    repeat_key: str = Field("perturbations.seed", description="the key a repeated value's runs differ in")
    group: str | None = Field(None, description="the robustness score's group of this axis: the axes of one group "
                                                "pool their values (underact score); none: a group of its own")

    @model_validator(mode="after")
    def _one_way(self) -> Axis:
        given = [v is not None for v in (self.values, self.linspace, self.logspace)]
        if sum(given) != 1:
            raise ValueError("give exactly one of values, linspace, logspace")
        if self.logspace is not None and min(self.logspace.start, self.logspace.stop) <= 0:
            raise ValueError("logspace needs start and stop > 0")
        if self.values is not None and not self.values:
            raise ValueError("values must not be empty")
        if any("=" not in s for s in self.set):
            raise ValueError("set: each entry is key=value")
        if self.repeat > 1 and self.repeat_key == self.key:
            raise ValueError("repeat_key: the axis's own key; its runs must differ in another")
        return self

    @property
    def group_name(self) -> str:
        """The robustness score's group of this axis: ``group``, else its key."""
        return self.group or self.key

    def expand(self) -> list[Any]:
        if self.values is not None:
            return list(self.values)
        if self.linspace is not None:
            r = self.linspace
            return np.linspace(r.start, r.stop, r.num).tolist()
        r = self.logspace
        assert r is not None
        return np.geomspace(r.start, r.stop, r.num).tolist()


class Distribution(Strict):
    """A dotted config key and the distribution of its random samples (exactly one)."""

    key: str = Field(description="a dotted config key")
    uniform: tuple[float, float] | None = Field(None, description="low, high")
    normal: tuple[float, float] | None = Field(None, description="mean, standard deviation")
    log_uniform: tuple[float, float] | None = Field(None, description="low, high (> 0)")

    @model_validator(mode="after")
    def _one_way(self) -> Distribution:
        if sum(v is not None for v in (self.uniform, self.normal, self.log_uniform)) != 1:
            raise ValueError("give exactly one of uniform, normal, log_uniform")
        if self.log_uniform is not None and min(self.log_uniform) <= 0:
            raise ValueError("log_uniform needs low, high > 0")
        return self

    def sample(self, rng: np.random.Generator, n: int) -> list[float]:
        if self.uniform is not None:
            return rng.uniform(*self.uniform, n).tolist()
        if self.normal is not None:
            return rng.normal(*self.normal, n).tolist()
        assert self.log_uniform is not None
        low, high = np.log(self.log_uniform)
        return np.exp(rng.uniform(low, high, n)).tolist()


class RandomSamples(Strict):
    """Monte Carlo: ``samples`` draws of every key, reproducible for ``seed``."""

    samples: PositiveInt = Field(description="points drawn")
    seed: int = Field(0, ge=0, description="seed of the draws")
    keys: list[Distribution] = Field(min_length=1, description="the keys drawn, each with its distribution")


class Success(Strict):
    """When a run counts as a success."""

    max_final_error: PositiveFloat | None = Field(
        None, description="every |final error| below this [deg; m for a cart]; none: the base config's "
                          "simulation.success_bound")


class SweepConfig(Strict):
    """A sweep file."""

    name: str = Field(description="names the default output, results/NAME_sweep.h5")
    base: str = Field(description="experiment config, relative to the sweep file")
    controllers: list[ControllerName] = Field(min_length=1, description="the controllers run at every point")
    set: list[str] = Field(default_factory=list, description="overrides applied to every point")
    axes: list[Axis] = Field(default_factory=list, description="the axes: their product (combine: grid) or each "
                                                               "alone (combine: each)")
    combine: Literal["grid", "each"] = Field(
        "grid", description="grid: every combination of the axes' values; each: every axis stepped alone, the other "
                            "keys at the base config's values (robustness curves, one per axis)")
    random: RandomSamples | None = None
    success: Success = Success()

    @field_validator("name")
    @classmethod
    def _file_name(cls, name: str) -> str:
        return checked_name(name)

    @field_validator("controllers")
    @classmethod
    def _once_each(cls, names: list[str]) -> list[str]:
        return once_each(names)

    @model_validator(mode="after")
    def _has_points(self) -> SweepConfig:
        if not self.axes and self.random is None:
            raise ValueError("give axes, random samples or both")
        keys = [a.key for a in self.axes] + [d.key for d in (self.random.keys if self.random else [])]
        if len(set(keys)) != len(keys):
            raise ValueError("a key is swept twice")
        if self.combine == "each" and not self.axes:
            raise ValueError("combine: each steps axes; give axes")
        if self.combine == "grid":
            for a in self.axes:
                what = "set" if a.set else "repeat" if a.repeat > 1 else "group" if a.group else None
                if what:
                    raise ValueError(f"an axis's {what} needs combine: each (a grid point belongs to every axis)")
        return self

    @property
    def keys(self) -> list[str]:
        """The keys the points set: the axes', the random samples', then the repeated axes' ``repeat_key``."""
        swept = [a.key for a in self.axes] + [d.key for d in (self.random.keys if self.random else [])]
        return swept + list(dict.fromkeys(a.repeat_key for a in self.axes if a.repeat > 1 and a.repeat_key
                                          not in swept))

    def points(self) -> list[dict[str, Any]]:
        """Every point as ``{key: value}``: the grid product (or each axis's values in turn), times the random
        samples."""
        if self.combine == "each":
            grid = [{**_assignments(a.set), a.key: value, **({a.repeat_key: r} if a.repeat > 1 else {})}
                    for a, value, r in self._each_runs()] or [{}]
        else:
            grid = [dict(zip([a.key for a in self.axes], combo))
                    for combo in itertools.product(*(a.expand() for a in self.axes))] or [{}]
        samples: list[dict[str, Any]] = [{}]
        if self.random is not None:
            rng = np.random.default_rng(self.random.seed)
            drawn = {d.key: d.sample(rng, self.random.samples) for d in self.random.keys}
            samples = [{k: v[i] for k, v in drawn.items()} for i in range(self.random.samples)]
        return [{**g, **s} for g in grid for s in samples]

    def _each_runs(self) -> list[tuple[Axis, Any, int]]:
        """combine: each: every run of every axis as (axis, value, repetition)."""
        return [(a, value, r) for a in self.axes for value in a.expand() for r in range(a.repeat)]

    def tested_values(self) -> dict[str, list[list[int]]]:
        """combine: each: the robustness score's groups (:attr:`Axis.group_name`), each a list of tested values,
        each value the indices of its points (its repetitions, times the random samples)."""
        if self.combine != "each":
            raise ValueError("a robustness score needs combine: each (every axis stepped alone)")
        samples = self.random.samples if self.random is not None else 1
        groups: dict[str, list[list[int]]] = {}
        runs = self._each_runs()
        for i, (a, _, r) in enumerate(runs):
            values = groups.setdefault(a.group_name, [])
            if r == 0:
                values.append([])
            values[-1].extend(range(i * samples, (i + 1) * samples))
        return groups


def _assignments(overrides: list[str]) -> dict[str, Any]:
    """``key=value`` overrides as ``{key: value}``, each value read as an override's is."""
    return {key.strip(): value for key, value in (split_override(o, "axis set") for o in overrides)}


def point_overrides(point: dict[str, Any]) -> list[str]:
    """``key=value`` overrides of one point (values as JSON, which the YAML parser reads back)."""
    return [f"{k}={json.dumps(v)}" for k, v in point.items()]


@dataclass
class Sweep:
    """A loaded, validated sweep: its file, base config and every point's config."""

    path: Path
    config: SweepConfig
    base: ExperimentConfig
    points: list[dict[str, Any]]
    configs: list[ExperimentConfig]

    @property
    def fingerprint(self) -> str:
        """What must not change between a run and its ``--resume``."""
        return json.dumps({"sweep": self.config.model_dump(mode="json"), "base": self.base.model_dump(mode="json")},
                          sort_keys=True)

    @property
    def success_bound(self) -> float:
        """A point's run is a success where every |final error| is below this [deg; m for a cart]:
        ``success.max_final_error``, else the base config's ``simulation.success_bound``."""
        bound = self.config.success.max_final_error
        return self.base.simulation.success_bound if bound is None else bound

    @property
    def sha256(self) -> str:
        """SHA-256 of the fingerprint, stored in the sweep file (``sweep_sha256``) for ``--resume``."""
        return hashlib.sha256(self.fingerprint.encode()).hexdigest()


def load_sweep(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> Sweep:
    """Load a sweep file, its base config, and validate every point before anything runs.

    Parameters
    ----------
    path : str or Path
        The sweep file.
    overrides : list of str
        ``KEY=VALUE`` for the base config, after the file's own ``set`` (the command line's ``--set``); kept
        in the sweep's ``set``, so that the results file records them and ``--resume`` checks them.

    Raises
    ------
    ConfigError
        One line naming the file, the point and the key.
    """
    path = Path(path)
    data = read_yaml(path)
    if "robot" in data and "base" not in data:
        raise ConfigError(f"{path}: an experiment config (it has robot:), not a sweep file: a sweep file names "
                          f"one as base:")
    try:
        sweep = SweepConfig.model_validate(data)
    except ValidationError as err:
        raise ConfigError(validation_message(str(path), err, dotted_keys(SweepConfig))) from None
    base_path = (path.parent / sweep.base).resolve()
    if not base_path.is_file():
        what = "a folder, not a file" if base_path.is_dir() else "no such file"
        raise ConfigError(f"{path}: base: {base_path}: {what}")
    base_data = read_yaml(base_path)
    for assignment in sweep.set:
        apply_override(base_data, assignment, f"{path}: set")
    for assignment in overrides:
        apply_override(base_data, assignment, f"{path}: --set")
    sweep = sweep.model_copy(update={"set": [*sweep.set, *overrides]})
    base = validate_config(base_data, f"{path}: base {sweep.base}")
    base = base.model_copy(update={"simulation": base.simulation.model_copy(update={"controllers": sweep.controllers})})
    resolved = base.model_dump(mode="json")
    for key in sweep.keys:
        resolve_key(resolved, key, f"{path}: base {sweep.base}: ")
    points, configs = sweep.points(), []
    frozen = pickle.dumps(resolved)  # a fresh copy per point (plain data: faster than a deep copy)
    for i, point in enumerate(points):
        data = pickle.loads(frozen)
        for key, value in point.items():  # each value as an override's ``KEY=VALUE`` gives it (JSON: plain)
            container, last = resolve_key(data, key, f"{path}: point {i}: override ", create=True)
            container[last] = json.loads(json.dumps(value))
        configs.append(validate_config(data, f"{path}: point {i}"))
    protocol = any(axis.group for axis in sweep.axes)  # a robustness protocol: its groups make one score
    if protocol and base.estimator.kind == "auto" and len({c.estimator_kind for c in configs}) > 1:
        raise ConfigError(f"{path}: estimator.kind: auto gives some points an estimator and others none (it reads "
                          f"each point's sensing from its perturbation); a robustness score comes from one "
                          f"controller configuration: set estimator.kind to ekf or none")
    return Sweep(path, sweep, base, points, configs)


def sweep_to_yaml(sweep: Sweep) -> str:
    """The sweep file, resolved (defaults filled in), as YAML text."""
    return yaml.safe_dump(sweep.config.model_dump(mode="json"), sort_keys=False)
