"""Robot models: planar serial arms with passive joints (:mod:`.planar_arm`) and a cart-pole (:mod:`.cart_pole`),
one module each, on the interface of :mod:`.base`.

Both models are written in the form used throughout the paper (section II),

    M(q) q'' + c(q, q') + g(q) + d(q') = B tau,

with state ``x = [q, q']`` of dimension ``2 n``. ``B`` selects the active
joints. The passive joints carry no torque.

Friction ``d`` is viscous plus dry (Coulomb) friction per joint. The dry part
is smoothed so that the discrete map is differentiable::

    d_i(q'_i) = b_i q'_i + c_i tanh(q'_i / eps)

with the smoothing velocity ``eps`` [rad/s or m/s]. As ``eps -> 0`` this
tends to ``c_i sign(q'_i)``.

Input modes
-----------
``torque``
    ``u`` holds the torques [N m] (forces [N] for a prismatic joint) of the
    active joints.
``acceleration``
    ``u`` holds the accelerations [rad/s^2] of the active joints; the passive
    accelerations follow from the passive rows of the dynamics, and the torque
    that realises them is available from :meth:`implied_torque`.

The numpy methods here are the readable, closed-form statement of the models.
Each model's module also holds its compiled inverse dynamics, which the kernels
of :mod:`underact_cli.core.kernels` integrate (with exact derivatives) at speed;
tests check one against the other.
"""

from __future__ import annotations

from .base import INPUT_MODES, MISMATCH_PARAMETERS, InputMode, RigidBodyModel, forward_dynamics, smoothed_friction
from .cart_pole import KIND_CART_POLE, CartPole
from .planar_arm import KIND_PLANAR_ARM, Link, PlanarArm

#: Every robot model.
Robot = PlanarArm | CartPole

__all__ = ["INPUT_MODES", "KIND_CART_POLE", "KIND_PLANAR_ARM", "MISMATCH_PARAMETERS", "CartPole", "InputMode", "Link",
           "PlanarArm", "RigidBodyModel", "Robot", "forward_dynamics", "smoothed_friction"]
