# The double-pendulum benchmark's robustness protocol for the acrobot swing-up (its robustness leaderboard
# v2: dfki-ric-underactuated-lab/double_pendulum, leaderboard/acrobot/robustness_v2/benchmark_controller.py):
# every axis stepped alone from the benchmark's setting (acrobot_swingup.yaml), 21 values each, a run a
# success where its final state lies within 0.35 rad of upright on both angles and 1 rad/s on both velocities.
# Score it with `underact score RESULT`: per group the share of values passing (a noise level passes where
# more than half of its 10 runs succeed), the robustness score their mean (docs/benchmark.md).
#
# Their parameters in ours: inertias about the joints held while m r or m changes (inertia_about: joint);
# their Coulomb friction cf arctan(100 v) as c tanh(v / eps) with c = cf pi / 2 and eps = pi / 200 rad/s
# (the same slope at rest and the same saturation); their motor inertia Ir through a gear ratio of 6 as the
# plant's motors' rotors (the model has none); their velocity noise 0..0.5 rad/s in deg/s.
name: acrobot_robustness
base: acrobot_swingup.yaml
controllers: [no+lqr, el+lqr]
combine: each
set:
  - estimator.kind=ekf                               # one estimator at every point, whatever its perturbation
  - "estimator.delays=[0, 0.002, 0.004, 0.006, 0.008, 0.01, 0.012, 0.014, 0.016, 0.018, 0.02, 0.022, 0.024, 0.026, 0.028, 0.03, 0.032, 0.034, 0.036, 0.038, 0.04]"  # s: the delays it considers
  - estimator.prune=50
  - estimator.process_velocity=5                     # deg/s per sample: what the model misses (the torque noise)
  - estimator.disturbance=0.2                        # N m per sample: what adds to the driven joint's torque (a
                                                     # pulse, a lagging motor, friction), estimated with the state
  - estimator.compensate=true                        # and taken off the torque sent: a disturbance observer
  - simulation.success=final_state
  - simulation.success_bound=20.053522829578812      # deg: 0.35 rad
  - simulation.success_velocity_bound=57.29577951308232  # deg/s: 1 rad/s
  - simulation.divergence_bound=36000                # deg: the benchmark judges the final state alone; an arm
                                                     # knocked over the top may still be caught upright
  - perturbations.plant.inertia_about=joint
  - perturbations.plant.negative_friction=true
  - robot.friction_smoothing=0.015707963267948967    # rad/s: pi / 200
  - perturbations.plant.scale.com=[1, 1]
  - perturbations.plant.scale.mass=[1, 1]
  - perturbations.plant.scale.inertia=[1, 1]
  - perturbations.plant.offset.viscous=[0, 0]
  - perturbations.plant.offset.dry=[0, 0]
  - perturbations.plant.gear_ratio=6
axes:
  # model parameters: 10 axes, pooled into one score
  - {key: perturbations.plant.motor_inertia, linspace: {start: 0.0, stop: 1.0e-4, num: 21}, group: model}   # Ir
  - {key: perturbations.plant.scale.com.0, linspace: {start: 0.75, stop: 1.25, num: 21}, group: model}      # m1 r1
  - {key: perturbations.plant.scale.inertia.0, linspace: {start: 0.75, stop: 1.25, num: 21}, group: model}  # I1
  - {key: perturbations.plant.offset.viscous.0, linspace: {start: -0.1, stop: 0.1, num: 21}, group: model}  # b1 [N m s]
  - {key: perturbations.plant.offset.dry.0, linspace: {start: -0.3141592653589793, stop: 0.3141592653589793, num: 21},
     group: model}                                   # cf1 -0.2..0.2 N m
  - {key: perturbations.plant.scale.com.1, linspace: {start: 0.75, stop: 1.25, num: 21}, group: model}      # m2 r2
  - {key: perturbations.plant.scale.mass.1, linspace: {start: 0.75, stop: 1.25, num: 21}, group: model}     # m2
  - {key: perturbations.plant.scale.inertia.1, linspace: {start: 0.75, stop: 1.25, num: 21}, group: model}  # I2
  - {key: perturbations.plant.offset.viscous.1, linspace: {start: -0.1, stop: 0.1, num: 21}, group: model}  # b2
  - {key: perturbations.plant.offset.dry.1, linspace: {start: -0.3141592653589793, stop: 0.3141592653589793, num: 21},
     group: model}                                   # cf2
  # velocity noise 0..0.5 rad/s and torque noise 0..1.1 N m, each level 10 runs
  - {key: perturbations.noise.velocity, linspace: {start: 0.0, stop: 28.64788975654116, num: 21}, repeat: 10,
     group: velocity_noise}
  - {key: perturbations.torque_noise, linspace: {start: 0.0, stop: 1.1, num: 21}, repeat: 10, group: torque_noise}
  # the motor's step response: u_last + r (u - u_last) at every 2 ms step
  - {key: perturbations.motor.responsiveness, linspace: {start: 0.1, stop: 2.0, num: 21}, group: responsiveness}
  # the measurement's delay, positions and velocities
  - {key: perturbations.delay.measurement, linspace: {start: 0.0, stop: 0.04, num: 21}, group: delay}
  # 50 draws of three Gaussian torque pulses per joint: sigma 0.05-0.1 s, 0.5-5 N m, all at least 1 s apart
  - key: perturbations.pushes.seed
    linspace: {start: 0, stop: 49, num: 50}
    group: perturbations
    set: [perturbations.pushes.count=3, perturbations.pushes.placement=staggered, perturbations.pushes.shape=gaussian,
          "perturbations.pushes.width=[0.3, 0.6]", "perturbations.pushes.amplitude=[0.5, 5.0]",
          perturbations.pushes.spacing=1.0, perturbations.pushes.on=actuators]
