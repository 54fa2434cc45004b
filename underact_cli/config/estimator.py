"""The config's ``estimator`` section: the state estimator between the sensors and every controller."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, NonNegativeFloat, PositiveFloat

from ..schema import Strict


class EstimatorConfig(Strict):
    """``estimator``: an extended Kalman filter on the controllers' model (:mod:`underact_cli.core.estimation`),
    fed the measured positions and the inputs sent; every controller acts on its estimate. Its noise model is its
    own, never the plant's perturbation. Standard deviations per controller sample ``T_S``, in the joints' units."""

    kind: Literal["auto", "ekf", "none"] = Field(
        "auto", description="auto: ekf where the config declares sensing that is not the state (encoders, a "
                            "velocity estimate, measurement noise or delay), else none; ekf; none: the raw "
                            "measurement")
    process_position: PositiveFloat = Field(0.005, description="what the model misses per sample, positions "
                                                               "[deg, m]")
    process_velocity: PositiveFloat = Field(0.5, description="what the model misses per sample, velocities "
                                                             "[deg/s, m/s]")
    measurement_position: PositiveFloat = Field(0.05, description="the position sensor's noise [deg, m]")
    measurement_velocity: PositiveFloat | None = Field(None, description=(
        "the velocity sensor's noise [deg/s, m/s]; null: the measured velocities are not used, the filter "
        "estimates them from the positions and the model"))
    initial_position: PositiveFloat = Field(0.5, description="the initial estimate's uncertainty [deg, m]")
    initial_velocity: PositiveFloat = Field(5.0, description="the initial estimate's uncertainty [deg/s, m/s]")
    divergence: PositiveFloat = Field(1e4, description="a normalised innovation above this marks the estimator "
                                                       "diverged (the run goes on with the raw measurement)")
    delays: list[NonNegativeFloat] = Field([0.0], min_length=1, description=(
        "the measurement delays the estimator considers [s], whole multiples of T_S: one is a known delay (the "
        "filter runs that far behind and predicts to the present with the inputs sent), several a bank that "
        "picks the likeliest online; its own setting, never the plant's"))
    memory: PositiveFloat = Field(0.1, description="the time constant over which the bank's likelihoods forget "
                                                   "[s]")
    prune: PositiveFloat = Field(200.0, description="a candidate delay whose score (-2 ln likelihood) exceeds the "
                                                    "best's by this is dropped for the rest of the run")
    disturbance: NonNegativeFloat = Field(0.0, description=(
        "the actuators' disturbance, what adds to the input sent (a push on a driven joint, unmodelled friction, a "
        "motor that lags), estimated with the state as a random walk of this change per sample [N m, or the "
        "input's unit]; 0: none"))
    compensate: bool = Field(False, description="send the controller's input less the estimated disturbance (a "
                                                "disturbance observer); needs estimator.disturbance")
