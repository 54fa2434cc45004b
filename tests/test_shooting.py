"""Multiple shooting (core/planning/shooting.py): its residual and exact Jacobian, and the swing-up it plans where
single shooting cannot."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from underact_cli.core.models import Link, PlanarArm
from underact_cli.core.planning import MotionProblem, PlanningSettings, plan_feedforward
from underact_cli.core.planning.shooting import MultipleShooting, segment_count
from underact_cli.core.timing import Timing

from .conftest import random_arm

#: The double-pendulum benchmark's arm (design C.1, model 1.0; inertias about the centres of mass) as a
#: pendubot, in our angles: hanging is q1 = -90 deg.
PENDUBOT = PlanarArm((Link(0.2, 0.5234602302310271, 0.2, 0.010948790382272026, active=True),
                      Link(0.3, 0.6255677234174437, 0.25569305436052964, 0.009970894693799519, active=False)),
                     gravity=9.81)
HANGING, UPRIGHT = np.array([-np.pi / 2, 0.0]), np.array([np.pi / 2, 0.0])


def test_the_residual_has_its_exact_jacobian(rng):
    """Against central differences of the residual, on a random 3-link arm under gravity."""
    arm = random_arm(3, rng, gravity=9.81)
    problem = MotionProblem.rest_to_rest(arm, Timing(0.2, 8, 1, 4, 2), np.zeros(3), np.array([0.6, -0.4, 0.3]))
    shooting = MultipleShooting(problem, 3)
    u = 0.3 * rng.standard_normal(problem.shape)
    s = shooting.initial_states() + 0.05 * rng.standard_normal((2, 6))
    r, J = shooting.residual(u, s)
    z = np.concatenate([u.ravel(), s.ravel()])
    h = 1e-6
    numeric = np.empty_like(J)
    for j in range(z.size):
        plus, minus = z.copy(), z.copy()
        plus[j] += h
        minus[j] -= h
        rp = shooting.residual(plus[:u.size].reshape(u.shape), plus[u.size:].reshape(s.shape))[0]
        rm = shooting.residual(minus[:u.size].reshape(u.shape), minus[u.size:].reshape(s.shape))[0]
        numeric[:, j] = (rp - rm) / (2 * h)
    np.testing.assert_allclose(J, numeric, atol=1e-7 * np.abs(J).max())
    assert r.shape == (18,) and J.shape == (18, 8 + 12)


def test_the_residual_of_a_rollout_split_at_its_own_states_is_its_terminal_error(rng):
    """With the states at the segment boundaries taken from the rollout itself, the continuity rows vanish and
    the last block is the single-shooting terminal error."""
    arm = random_arm(2, rng)
    problem = MotionProblem.rest_to_rest(arm, Timing(0.3, 7, 2, 3, 2), np.zeros(2), np.array([0.5, 0.2]))
    shooting = MultipleShooting(problem, 3)
    u = rng.standard_normal(problem.shape)
    X = problem.model.trajectory(problem.x_start, problem.timing.hold(u))
    s = X[[start * problem.block_len for start, _ in shooting.bounds[1:]]]
    r, _ = shooting.residual(u, s)
    np.testing.assert_allclose(r[:-4], 0.0, atol=1e-12)
    np.testing.assert_allclose(r[-4:], problem.terminal(u).e, atol=1e-12)
    assert [b - a for a, b in shooting.bounds] == [3, 2, 2]


def test_segment_count_defaults_to_one_per_three_values_within_two_and_m():
    settings = PlanningSettings()
    assert [segment_count(settings, m) for m in (2, 6, 30, 100)] == [2, 2, 10, 33]
    assert segment_count(replace(settings, shooting_segments=50), 30) == 30


@pytest.mark.slow
def test_the_pendubot_swing_up_is_found_by_multiple_shooting_where_single_shooting_stalls():
    """Hanging to upright in 1.5 s (T = 50 ms, the shipped benchmark config's): none of the single-shooting first
    attempts reaches the goal, the multiple-shooting ones do; the plan reaches it to the tolerance and its motion
    indeed ends upright at rest (the minimum-norm phase cut short: this is about reaching the goal)."""
    timing = Timing(0.05, 30, 1, 5, 5)
    settings = PlanningSettings(random_starts=1, continuation_stages=3, round_starts=2, search_rounds=0,
                                kkt_iterations=2)
    plan = plan_feedforward(PENDUBOT, timing, HANGING, UPRIGHT, settings)
    first = [a for a in plan.attempts if a.kind in ("direct from zero", "random starts", "goal continuation")]
    shooting = [a for a in plan.attempts if a.kind == "multiple shooting"]
    assert first and not any(a.converged for a in first)
    assert any(a.converged for a in shooting) and plan.strategy.startswith("multiple shooting in 10 segments")
    assert plan.residual < settings.tolerance
    model = MotionProblem.rest_to_rest(PENDUBOT, timing, HANGING, UPRIGHT).model
    end = model.rollout(np.r_[HANGING, 0, 0], timing.hold(plan.u_hat), jacobians=False)[0]
    np.testing.assert_allclose(end, np.r_[UPRIGHT, 0, 0], atol=1e-9)
