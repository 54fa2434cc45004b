"""The config's ``estimator`` section: the state estimator between the sensors and every controller."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, PositiveFloat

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
    initial_position: PositiveFloat = Field(0.5, description="the initial estimate's uncertainty [deg, m]")
    initial_velocity: PositiveFloat = Field(5.0, description="the initial estimate's uncertainty [deg/s, m/s]")
    divergence: PositiveFloat = Field(1e4, description="a normalised innovation above this marks the estimator "
                                                       "diverged (the run goes on with the raw measurement)")
