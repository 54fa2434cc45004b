"""Shared fixtures: robots of the paper's kind and random states."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest

from underact_cli.core.models import CartPole, Link, PlanarArm

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"


def random_arm(n: int, rng: np.random.Generator, input_mode: str = "torque", gravity: float = 0.0,
               friction: bool = True) -> PlanarArm:
    """An n-link arm with random plausible parameters; joint 1 active, joint n-1 active for n >= 4."""
    links = []
    for i in range(n):
        length = rng.uniform(0.2, 0.5)
        mass = rng.uniform(0.3, 2.0)
        links.append(Link(length=length, mass=mass, com=rng.uniform(0.3, 0.7) * length,
                          inertia=mass * length**2 / 12 * rng.uniform(0.5, 1.5),
                          active=(i == 0 or (n >= 4 and i == n - 2)),
                          viscous=rng.uniform(0.0, 0.05) if friction else 0.0,
                          dry=rng.uniform(0.0, 0.1) if friction else 0.0))
    return PlanarArm(tuple(links), friction_smoothing=0.05, gravity=gravity, input_mode=input_mode)


def cart_pole(input_mode: str = "torque") -> CartPole:
    return CartPole(cart_mass=1.0, pole_mass=0.3, pole_com=0.25, pole_inertia=0.006, pole_length=0.5,
                    cart_viscous=0.1, cart_dry=0.2, pole_viscous=0.002, pole_dry=0.01, input_mode=input_mode)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@functools.lru_cache(maxsize=None)
def paper_plan(name: str):
    """The shipped config ``name`` and its plan, planned once per test session."""
    import underact_cli as ua

    config = ua.load_config(CONFIGS / name)
    return config, ua.plan(config)
