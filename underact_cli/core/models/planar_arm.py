"""The planar serial arm: ``n >= 2`` revolute joints in relative angles, any active/passive pattern, in the
horizontal plane or under gravity (paper section II; Fig. 1).

The numpy methods of :class:`PlanarArm` are the readable, closed-form statement of the model;
:func:`mass_bias` and :func:`id_jacobians` are its compiled inverse dynamics (in absolute angles, with exact
derivatives), which :mod:`underact_cli.core.kernels` integrates. Tests check one against the other.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from .base import INPUT_MODES, MISMATCH_PARAMETERS, Array, InputMode, RigidBodyModel, smoothed_friction
from .scratch import ALPHA, BIAS, CD, COS, DFRIC, JQ, JQD, MASS, OMEGA, SD, SIN, add_friction, inline

#: The arm's model id in the compiled kernels.
KIND_PLANAR_ARM = 0

@dataclass(frozen=True)
class Link:
    """One link of a planar arm and the revolute joint that drives it.

    Attributes
    ----------
    length : float
        Distance from this link's joint to the next joint [m].
    mass : float
        Link mass [kg].
    com : float
        Distance of the centre of mass from this link's joint, along the link [m].
    inertia : float
        Moment of inertia about the centre of mass, perpendicular to the plane [kg m^2].
    active : bool
        True if the joint has an actuator, False for a passive joint.
    viscous : float
        Viscous friction coefficient of the joint [N m s/rad].
    dry : float
        Dry (Coulomb) friction torque of the joint [N m].
    com_offset : float
        Distance of the centre of mass from the link's line (joint to next joint), to the left of it as seen
        from above the plane (the side of increasing angle) [m]; 0 for a centre of mass on the line.
    """

    length: float
    mass: float
    com: float
    inertia: float
    active: bool
    viscous: float = 0.0
    dry: float = 0.0
    com_offset: float = 0.0


@dataclass(frozen=True)
class PlanarArm(RigidBodyModel):
    """Planar serial arm with ``n >= 2`` revolute joints (relative angles).

    Joint angle ``q_i`` is the angle of link ``i`` relative to link ``i - 1``
    (``q_1`` relative to the base x axis), so the absolute angle of link ``i``
    is ``theta_i = q_1 + ... + q_i``. Gravity, if any, acts in the plane along
    ``-y``; the default 0 is the paper's horizontal plane.

    Attributes
    ----------
    links : tuple of Link
        Links from base to tip.
    friction_smoothing : float
        Smoothing velocity ``eps`` of the dry friction [rad/s].
    gravity : float
        In-plane gravitational acceleration [m/s^2]; 0 for a horizontal plane.
    input_mode : {"torque", "acceleration"}
        What the input ``u`` is, see the module docstring.
    motor_inertia : float
        Rotor inertia of each joint's motor [kg m^2] (see :meth:`rotor_matrix`); 0: the motors' rotors are
        not modelled.
    gear_ratio : float
        Each motor's gear ratio: its rotor turns ``gear_ratio`` times as fast as its joint.
    """

    links: tuple[Link, ...]
    friction_smoothing: float = 0.05
    gravity: float = 0.0
    input_mode: InputMode = "torque"
    motor_inertia: float = 0.0
    gear_ratio: float = 1.0
    kind: int = field(default=KIND_PLANAR_ARM, init=False)

    def __post_init__(self) -> None:
        if len(self.links) < 2:
            raise ValueError("a planar arm needs at least 2 links")
        if not any(link.active for link in self.links):
            raise ValueError("a planar arm needs at least one active joint")
        if self.input_mode not in INPUT_MODES:
            raise ValueError(f"unknown input mode {self.input_mode!r}")

    # -- structure -------------------------------------------------------
    @property
    def n(self) -> int:
        return len(self.links)

    @property
    def active(self) -> NDArray[np.int64]:
        return np.array([i for i, link in enumerate(self.links) if link.active], dtype=np.int64)

    @property
    def n_u(self) -> int:
        return sum(link.active for link in self.links)

    @property
    def coordinate_is_angle(self) -> NDArray[np.bool_]:
        return np.ones(self.n, dtype=bool)

    def with_input_mode(self, input_mode: InputMode) -> PlanarArm:
        return replace(self, input_mode=input_mode)

    def with_dry_friction_scaled(self, scale: float) -> PlanarArm:
        return replace(self, links=tuple(replace(link, dry=scale * link.dry) for link in self.links))

    def perturbed(self, factors: Mapping[str, Array], offsets: Mapping[str, Array]) -> PlanarArm:
        return replace(self, links=tuple(
            replace(link, **{p: factors[p][i] * getattr(link, p) + offsets[p][i] for p in MISMATCH_PARAMETERS})
            for i, link in enumerate(self.links)))

    def mismatch_values(self) -> Iterator[tuple[str, str, float]]:
        for i, link in enumerate(self.links):
            for parameter in MISMATCH_PARAMETERS:
                yield parameter, f"link {i + 1}", float(getattr(link, parameter))

    # -- closed-form dynamics ---------------------------------------------
    def coupling_matrix(self) -> Array:
        """Constant coefficients ``C`` of the mass matrix in absolute angles, (n, n) [kg m^2].

        In absolute angles ``theta`` the kinetic energy is
        ``1/2 sum_jk (C_jk cos(theta_j - theta_k) + S_jk sin(theta_j - theta_k)) theta'_j theta'_k`` with
        ``C_jk = sum_{i >= max(j,k)} m_i a_ij a_ik + delta_jk (I_j + m_j o_j^2)``, where
        ``a_ij`` is ``l_j`` for ``j < i``, the centre-of-mass distance for
        ``j = i`` and 0 otherwise, and ``o_j`` the centre of mass's offset from the link's line
        (:meth:`offset_coupling` for ``S``).
        """
        lever, masses, offsets = self._lever_arms(), self._masses(), self._offsets()
        inertias = np.array([link.inertia for link in self.links])
        return lever.T @ (masses[:, None] * lever) + np.diag(inertias + masses * offsets**2)

    def offset_coupling(self) -> Array:
        """Coefficients ``S`` of the mass matrix's sine terms (see :meth:`coupling_matrix`), (n, n) [kg m^2]:
        ``S_jk = m_k l_j o_k`` for ``j < k`` (link k's offset centre of mass against the joints before it),
        ``S = -S^T``; zero for centres of mass on the links' lines."""
        lengths = np.array([link.length for link in self.links])
        upper = np.triu(np.outer(lengths, self._masses() * self._offsets()), 1)
        return upper - upper.T

    def gravity_coefficients(self) -> Array:
        """``G_j = g sum_i m_i a_ij``: gravity torque on absolute angle j is ``G_j cos(theta_j) -
        H_j sin(theta_j)``, (n,) [N m] (:meth:`offset_gravity` for ``H``)."""
        return self.gravity * (self._masses() @ self._lever_arms())

    def offset_gravity(self) -> Array:
        """``H_j = g m_j o_j``, the gravity of link j's offset centre of mass (see :meth:`gravity_coefficients`),
        (n,) [N m]."""
        return self.gravity * self._masses() * self._offsets()

    def _masses(self) -> Array:
        return np.array([link.mass for link in self.links])

    def _offsets(self) -> Array:
        return np.array([link.com_offset for link in self.links])

    def _lever_arms(self) -> Array:
        """``a_ij``: lever of absolute angle ``j`` on the centre of mass of link ``i``, (n, n) [m]."""
        lever = np.zeros((self.n, self.n))
        for i, link in enumerate(self.links):
            lever[i, :i] = [self.links[j].length for j in range(i)]
            lever[i, i] = link.com
        return lever

    def rotor_matrix(self) -> Array:
        """The motors' rotors' constant share of the mass matrix, (n, n) [kg m^2].

        Joint ``i``'s motor sits on link ``i - 1`` (the base for the first) and its rotor, of inertia
        ``I_r``, turns at ``theta'_{i-1} - r q'_i`` (``r`` the gear ratio): its kinetic energy
        ``1/2 I_r (v_i . q')^2``, ``v_i = sum_{j<i} e_j - r e_i``, adds ``I_r sum_i v_i v_i^T`` to ``M``. For
        two joints: ``I_r [[r^2 + 1, -r], [-r, r^2]]``, the double-pendulum benchmark's motor inertia.
        """
        v = np.tril(np.ones((self.n, self.n)), -1) - self.gear_ratio * np.eye(self.n)  # row i: v_i
        return self.motor_inertia * v.T @ v

    def mass_matrix(self, q: Array) -> Array:
        theta = np.cumsum(q)
        delta = theta[:, None] - theta[None, :]
        H = self.coupling_matrix() * np.cos(delta) + self.offset_coupling() * np.sin(delta)
        L = np.tril(np.ones((self.n, self.n)))
        M = L.T @ H @ L
        return M + self.rotor_matrix() if self.motor_inertia else M

    def coriolis(self, q: Array, qd: Array) -> Array:
        theta, omega = np.cumsum(q), np.cumsum(qd)
        delta = theta[:, None] - theta[None, :]
        s = (self.coupling_matrix() * np.sin(delta) - self.offset_coupling() * np.cos(delta)) @ omega**2
        return np.cumsum(s[::-1])[::-1]  # L^T s

    def gravity_torque(self, q: Array) -> Array:
        theta = np.cumsum(q)
        g_theta = self.gravity_coefficients() * np.cos(theta) - self.offset_gravity() * np.sin(theta)
        return np.cumsum(g_theta[::-1])[::-1]

    def friction(self, qd: Array) -> Array:
        viscous = np.array([link.viscous for link in self.links])
        dry = np.array([link.dry for link in self.links])
        return smoothed_friction(qd, viscous, dry, self.friction_smoothing)

    def joint_positions(self, q: Array) -> Array:
        theta = np.cumsum(q)
        lengths = np.array([link.length for link in self.links])
        steps = lengths[:, None] * np.stack([np.cos(theta), np.sin(theta)], axis=1)
        return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])

    # -- kernel data ---------------------------------------------------------
    def kernel_param_names(self) -> list[str]:
        n = range(1, self.n + 1)
        return ([f"b_{i} viscous friction [N m s/rad]" for i in n] + [f"c_{i} dry friction [N m]" for i in n]
                + ["eps friction smoothing [rad/s]"]
                + [f"C_{j}{k} coupling of absolute angles {j}, {k} [kg m^2]" for j in n for k in n]
                + [f"G_{j} gravity on absolute angle {j} [N m]" for j in n]
                + [f"S_{j}{k} offset coupling of absolute angles {j}, {k} [kg m^2]" for j in n for k in n]
                + [f"H_{j} offset gravity on absolute angle {j} [N m]" for j in n]
                + ["off_line 1 where a centre of mass lies off its link's line, else 0",
                   "rotors 1 where the motors' rotor inertia is modelled, else 0"]
                + [f"R_{j}{k} rotors' mass matrix, joints {j}, {k} [kg m^2]" for j in n for k in n])

    def kernel_params(self) -> Array:
        # layout: [b (n), c (n), eps, C (n*n, row-major), G (n), S (n*n, row-major), H (n), off_line, rotors,
        #          R (n*n, row-major)]
        viscous = [link.viscous for link in self.links]
        dry = [link.dry for link in self.links]
        off_line = float(any(link.com_offset != 0.0 for link in self.links))
        return np.concatenate(
            [viscous, dry, [self.friction_smoothing], self.coupling_matrix().ravel(),
             self.gravity_coefficients(), self.offset_coupling().ravel(), self.offset_gravity(), [off_line],
             [float(self.motor_inertia != 0.0)], self.rotor_matrix().ravel()]
        ).astype(np.float64)



# -- compiled inverse dynamics (scratch layout: see .scratch) ------------------------
@inline
def _suffix_both(mats, a, n, first):
    """mats[a] <- L^T mats[a] L in place in rows ``first`` to ``n - 1``, L the lower-triangular matrix of ones
    (suffix sums; those rows need only rows ``first`` to ``n - 1`` of mats[a])."""
    for j in range(first, n):
        acc = 0.0
        for k in range(n - 1, -1, -1):
            acc += mats[a, j, k]
            mats[a, j, k] = acc
    for k in range(n):
        acc = 0.0
        for j in range(n - 1, first - 1, -1):
            acc += mats[a, j, k]
            mats[a, j, k] = acc


@inline
def _angle_differences(params, n, x, mats, vec, first):
    """``CD[j, k] = cos(theta_j - theta_k)`` and ``SD[j, k] = sin(theta_j - theta_k)`` in rows ``first`` to
    ``n - 1``, and, under gravity only, ``COS[j] = cos(theta_j)``, ``SIN[j] = sin(theta_j)``.

    ``theta_j - theta_k`` is the sum of the relative angles ``q_{k+1} .. q_j``: the sines and cosines of the
    relative angles (on the subdiagonal, one ``sin`` and ``cos`` each) give the rest by the angle-sum formulas,
    with the diagonal exactly 1 and 0, and the absolute angles' from ``q_0``'s the same way. A horizontal arm
    of n joints needs n - 1 of them.
    """
    og = 2 * n + 1 + n * n
    oh = og + n + n * n
    for i in range(1, n):
        mats[CD, i, i - 1] = np.cos(x[i])
        mats[SD, i, i - 1] = np.sin(x[i])
    for j in range(first, n):
        mats[CD, j, j] = 1.0
        mats[SD, j, j] = 0.0
        for k in range(j - 2, -1, -1):  # theta_j - theta_k = (theta_j - theta_{k+1}) + q_{k+1}
            c, s = mats[CD, k + 1, k], mats[SD, k + 1, k]
            mats[CD, j, k] = mats[CD, j, k + 1] * c - mats[SD, j, k + 1] * s
            mats[SD, j, k] = mats[SD, j, k + 1] * c + mats[CD, j, k + 1] * s
    for j in range(first, n):
        for k in range(j + 1, n):
            mats[CD, j, k] = mats[CD, k, j]
            mats[SD, j, k] = -mats[SD, k, j]
    gravity = False
    for j in range(n):
        gravity |= params[og + j] != 0.0 or params[oh + j] != 0.0
    if gravity:
        vec[COS, 0] = np.cos(x[0])
        vec[SIN, 0] = np.sin(x[0])
        for j in range(1, n):
            c, s = mats[CD, j, j - 1], mats[SD, j, j - 1]
            vec[COS, j] = vec[COS, j - 1] * c - vec[SIN, j - 1] * s
            vec[SIN, j] = vec[SIN, j - 1] * c + vec[COS, j - 1] * s


@inline
def mass_bias(params, n, x, mats, vec, first):
    """Planar arm in absolute angles theta = L q, the rows of joints ``first`` to ``n - 1`` (the rest of
    ``MASS`` and ``BIAS`` are left as they were: forward dynamics needs only the free joints' rows):

    M = L^T (C o cos(theta_j - theta_k) + S o sin(theta_j - theta_k)) L + R,
    bias = L^T (C o sin(theta_j - theta_k) - S o cos(theta_j - theta_k)) omega^2
           + L^T (G o cos theta - H o sin theta) + d(q');
    the S and H terms only where a centre of mass lies off its link's line (the flag after H), the motors'
    rotors R only where they are modelled (the flag after that).
    """
    oc = 2 * n + 1  # offset of C (n*n, row-major), then G (n), S (n*n, row-major), H (n), the flag
    og = oc + n * n
    os_ = og + n
    oh = os_ + n * n
    off_line = params[oh + n] != 0.0
    omega = 0.0
    for j in range(n):
        omega += x[n + j]
        vec[OMEGA, j] = omega
    _angle_differences(params, n, x, mats, vec, first)
    for j in range(first, n):
        for k in range(n):
            mats[MASS, j, k] = params[oc + j * n + k] * mats[CD, j, k]
    if off_line:
        for j in range(first, n):
            for k in range(n):
                mats[MASS, j, k] += params[os_ + j * n + k] * mats[SD, j, k]
    _suffix_both(mats, MASS, n, first)
    orr = oh + n + 1  # the rotors' flag, then R (n*n, row-major)
    if params[orr] != 0.0:
        for j in range(first, n):
            for k in range(n):
                mats[MASS, j, k] += params[orr + 1 + j * n + k]
    acc = 0.0
    for j in range(n - 1, first - 1, -1):
        s = params[og + j] * vec[COS, j]
        for k in range(n):
            s += params[oc + j * n + k] * mats[SD, j, k] * vec[OMEGA, k] * vec[OMEGA, k]
        if off_line:
            s -= params[oh + j] * vec[SIN, j]
            for k in range(n):
                s -= params[os_ + j * n + k] * mats[CD, j, k] * vec[OMEGA, k] * vec[OMEGA, k]
        acc += s
        vec[BIAS, j] = acc
    add_friction(params, n, x, vec, first)


@inline
def id_jacobians(params, n, x, mats, vec, D, first):
    """dID/dq and dID/dq' at fixed q'' (reuses the trig of mass_bias), the rows of joints ``first`` to
    ``n - 1`` (as mass_bias).

    With P_jk = C_jk (sin(theta_jk) alpha_k - cos(theta_jk) omega_k^2)
              - S_jk (cos(theta_jk) alpha_k + sin(theta_jk) omega_k^2):
    dID_theta/dtheta = P - diag(rowsum P) - diag(G o sin theta + H o cos theta), and
    dID_theta/domega_jk = 2 (C_jk sin(theta_jk) - S_jk cos(theta_jk)) omega_k; both mapped by L^T (.) L.
    The S and H terms as in mass_bias.
    """
    oc = 2 * n + 1
    og = oc + n * n
    os_ = og + n
    oh = os_ + n * n
    off_line = params[oh + n] != 0.0
    acc = 0.0
    for j in range(n):
        acc += D[j, 0]
        vec[ALPHA, j] = acc
    for j in range(first, n):
        row = 0.0
        for k in range(n):
            cjk = params[oc + j * n + k]
            sd = mats[SD, j, k]
            p = cjk * (sd * vec[ALPHA, k] - mats[CD, j, k] * vec[OMEGA, k] * vec[OMEGA, k])
            mats[JQ, j, k] = p
            row += p
            mats[JQD, j, k] = 2.0 * cjk * sd * vec[OMEGA, k]
        mats[JQ, j, j] -= row + params[og + j] * vec[SIN, j]
        if off_line:
            row = 0.0
            for k in range(n):
                sjk = params[os_ + j * n + k]
                cd = mats[CD, j, k]
                p = -sjk * (cd * vec[ALPHA, k] + mats[SD, j, k] * vec[OMEGA, k] * vec[OMEGA, k])
                mats[JQ, j, k] += p
                row += p
                mats[JQD, j, k] -= 2.0 * sjk * cd * vec[OMEGA, k]
            mats[JQ, j, j] -= row + params[oh + j] * vec[COS, j]
    _suffix_both(mats, JQ, n, first)
    _suffix_both(mats, JQD, n, first)
    for i in range(first, n):
        mats[JQD, i, i] += vec[DFRIC, i]


