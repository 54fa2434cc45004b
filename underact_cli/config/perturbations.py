"""The ``perturbations`` section of an experiment config: how the plant differs from the controllers' model
(its parameters, its integration), what the controllers see of it (noise, encoders, velocity estimate, delay),
how its actuators act (delay, motor lag, gain and responsiveness, torque noise, limits) and what pushes it.
Units as in :mod:`underact_cli.config.experiment`."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, NonNegativeFloat, NonNegativeInt, PositiveFloat, PositiveInt

from ..schema import Strict

PerLink = float | list[float]


class ParameterChange(Strict):
    """Per-parameter factors (``scale``) or additions (``offset``); a number applies to every link."""

    mass: PerLink | None = Field(None, description="scale: factor; offset: addition [kg]")
    inertia: PerLink | None = Field(None, description="scale: factor; offset: addition [kg m^2]")
    length: PerLink | None = Field(None, description="scale: factor; offset: addition [m]")
    com: PerLink | None = Field(None, description="scale: factor; offset: addition [m]")
    viscous: PerLink | None = Field(None, description="scale: factor; offset: addition [N m s/rad; N s/m]")
    dry: PerLink | None = Field(None, description="scale: factor; offset: addition [N m; N]; an offset gives the "
                                                  "plant dry friction the model lacks")


class PlantConfig(Strict):
    """How the plant differs from the controller's model."""

    scale: ParameterChange = ParameterChange()
    offset: ParameterChange = ParameterChange()
    inertia_about: Literal["com", "joint"] = Field(
        "com", description="the inertia that scale.inertia and offset.inertia change and a change of mass or com "
                           "keeps: com (the link's own) or joint (about its joint, I + m r^2: the double-pendulum "
                           "benchmark's parameterisation); planar arms")
    negative_friction: bool = Field(False, description="let offsets make the plant's viscous and dry friction "
                                                       "negative, feeding energy in (the double-pendulum benchmark's "
                                                       "model-robustness axes)")
    motor_inertia: NonNegativeFloat = Field(
        0.0, description="the plant's rotor inertia of each joint's motor, in place of robot.motor_inertia (0: the "
                         "robot's): on the link before its joint (the base for the first), turning gear_ratio times as "
                         "fast as the joint [kg m^2] (the double-pendulum benchmark's Ir); planar arms, engine "
                         "internal")
    gear_ratio: PositiveFloat = Field(1.0, description="the motors' gear ratio, with motor_inertia")
    substeps: PositiveInt = Field(16, description="RK4 steps of the plant per T_S")
    engine: Literal["internal", "mujoco"] = Field(
        "internal", description="what integrates the plant: internal (the model's RK4) or mujoco (MuJoCo's model "
                                "of the arm and its RK4, at the same step; pip install 'underact[mujoco]')")
    model: Literal["parameters", "file"] = Field(
        "parameters", description="engine mujoco: MuJoCo's model of the arm's parameters (as MJCF), or of the "
                                  "robot's own file (urdf and mjcf kinds; scale of mass and inertia only)")


class NoiseConfig(Strict):
    """Gaussian measurement noise (standard deviations)."""

    position: NonNegativeFloat = Field(0.0, description="[deg]")
    velocity: NonNegativeFloat = Field(0.0, description="[deg/s]")


class EncoderConfig(Strict):
    """The joints' encoders: measured positions are whole multiples of their step."""

    counts_per_rev: PositiveFloat | list[PositiveFloat] | None = Field(
        None, description="counts per revolution (a cart's per metre), one value or one per joint; none: exact "
                          "positions")


class VelocityConfig(Strict):
    """What the controllers see of the velocities."""

    estimate: Literal["exact", "difference", "filtered"] = Field(
        "exact", description="exact: the plant's; difference: backward difference of the measured positions over "
                             "T_S; filtered: that difference through a first-order low-pass of cutoff")
    cutoff: PositiveFloat | None = Field(None, description="the low-pass's cutoff frequency [Hz], below the "
                                                           "Nyquist frequency 1 / (2 T_S)")


class DelayConfig(Strict):
    """Delays on the plant's grid (T_S / perturbations.plant.substeps)."""

    measurement: NonNegativeFloat = Field(0.0, description="the controller sees the measurement of this long ago "
                                                           "[s]")
    input: NonNegativeFloat = Field(0.0, description="the plant applies an input this long after it was computed "
                                                     "[s]")


class MotorConfig(Strict):
    """The actuators' dynamics."""

    time_constant: NonNegativeFloat = Field(0.0, description="the applied input follows the command through a "
                                                             "first-order lag of this time constant [s]; 0: at once")
    gain: PositiveFloat = Field(1.0, description="the applied input is gain x the command")
    responsiveness: float = Field(1.0, gt=0.0, le=2.0, description="the double-pendulum benchmark's motor: each "
                                          "plant step applies u_last + r (u - u_last); 1: as commanded, below 1 it "
                                          "lags, above 1 it overshoots")


class PulseConfig(Strict):
    """One push of the plant."""

    joint: PositiveInt = Field(description="the joint pushed, 1 = the first (a passive one too)")
    start: NonNegativeFloat = Field(description="[s]")
    width: PositiveFloat = Field(description="how long it lasts [s]")
    amplitude: float = Field(description="the generalised force [N m; N for a cart]")


class PushesConfig(Strict):
    """Pushes of the plant: random pulses of generalised force on the joints, and given ones."""

    count: NonNegativeInt | list[NonNegativeInt] = Field(0, description="random pushes per joint, one value for "
                                                                        "every joint or one per joint")
    width: tuple[PositiveFloat, PositiveFloat] = Field((0.02, 0.05), description="range of a random push's "
                                                                                 "width [s]")
    amplitude: NonNegativeFloat | tuple[NonNegativeFloat, NonNegativeFloat] = Field(
        (0.5, 1.0), description="a random push's magnitude, or the range it is drawn from [N m; N]; its sign random")
    spacing: NonNegativeFloat = Field(0.1, description="least time between two random pushes [s]: of a joint, end "
                                                       "to start (placement uniform); of any two, centre to "
                                                       "centre (placement staggered)")
    placement: Literal["uniform", "staggered"] = Field(
        "uniform", description="random pushes: uniform, each joint's anywhere in the run; staggered, all of them one "
                               "after another, spacing plus a random part of the room left apart, dealt out to the "
                               "joints at random (the double-pendulum benchmark's pulses)")
    seed: int = Field(0, ge=0, description="seed of the random pushes")
    pulses: list[PulseConfig] = Field(default_factory=list, description="given pushes, besides the random ones")
    shape: Literal["rectangle", "gaussian"] = Field(
        "rectangle", description="every push's shape: rectangle, its amplitude over its width; gaussian, peaking "
                                 "at its amplitude in the middle of its width, sigma = width / 6 (the "
                                 "double-pendulum benchmark's pulses)")
    on: Literal["joints", "actuators"] = Field(
        "joints", description="what the pushes act on: joints, every joint they are drawn for, a passive one too "
                              "(a hand on the arm); actuators, the driven joints alone, those drawn for a passive "
                              "joint dropped (the double-pendulum benchmark's plant, which passes every torque, its "
                              "pulses too, through its actuator selection matrix)")

    @property
    def magnitudes(self) -> tuple[float, float]:
        """The range of a random push's magnitude (a single value: both ends)."""
        a = self.amplitude
        return (a, a) if isinstance(a, float | int) else (float(a[0]), float(a[1]))


class PerturbationsConfig(Strict):
    """Initial errors, plant mismatch, sensing (noise, encoders, velocity estimate, delay), actuation (delay,
    motor lag and gain, torque noise) and input limits."""

    initial_error: list[float] | None = Field(None, description="position errors at t = 0 [deg]")
    initial_velocity_error: list[float] | None = Field(None, description="velocity errors at t = 0 [deg/s]")
    plant: PlantConfig = PlantConfig()
    noise: NoiseConfig = NoiseConfig()
    input_limit: PositiveFloat | None = Field(None, description="the plant's actuators saturate at |u| <= this, every "
                                              "active joint [input units]; none: robot.input_limit")
    encoder: EncoderConfig = EncoderConfig()
    velocity: VelocityConfig = VelocityConfig()
    delay: DelayConfig = DelayConfig()
    motor: MotorConfig = MotorConfig()
    pushes: PushesConfig = PushesConfig()
    torque_noise: NonNegativeFloat | list[NonNegativeFloat] = Field(
        0.0, description="standard deviation of the noise on the applied input, one value or one per active joint, "
                         "drawn per controller sample [input units]")
    seed: int = Field(0, ge=0, description="seed of the measurement and torque noise")
