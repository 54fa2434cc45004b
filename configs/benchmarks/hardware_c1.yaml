# The double-pendulum benchmark's real robot, design C.1, as its model_1.0 states it: the pendubot swing-up of
# its real-hardware leaderboard, the arm's friction and the motors' rotors included.
#
# model_1.0 (dfki-ric-underactuated-lab/double_pendulum, data/system_identification/identified_parameters/
# design_C.1/model_1.0/model_parameters.yml) was identified from the robot's own recordings; `underact identify`
# fits this arm to the same recordings (docs/identification.md). Conversions to ours: their inertias
# I1 = 0.031887, I2 = 0.050870 kg m^2 are about the joints, ours about the centres of mass (I - m r^2); their
# Coulomb friction cf atan(100 q') is ours dry tanh(q' / eps) with dry = cf pi / 2 and eps = pi / 200 rad/s (the
# same limit and the same slope at rest); their q = 0 hangs down, ours is measured from the horizontal.
# The motors (mjbots qdd100) have a gear ratio of 6 and a rotor inertia of 6.2872e-5 kg m^2; their torque limit
# is 10 N m (model_1.0's tl1, tl2).
name: hardware_c1
description: >
  Benchmark design C.1 as model_1.0 states the real robot, friction and rotors included: a pendubot swing-up in
  1.5 s, held upright 8.5 s; the paper's minimum-norm feedforward at T = 50 ms, NO tracking it, LQR holding.

robot:
  kind: planar_arm
  gravity: 9.81                  # m/s^2
  input: torque
  input_limit: 10.0              # N m, the shoulder's motor (the elbow's is off: a pendubot)
  friction_smoothing: 0.015707963267948967   # rad/s: pi / 200
  motor_inertia: 6.287203962819607e-05       # kg m^2, each motor's rotor
  gear_ratio: 6.0
  links:
    - {joint: active,  length: 0.2, mass: 0.5234602302310271, com: 0.2,                 inertia: 0.010948790382272026,
       viscous: 0.001, dry: 0.25132741228718347}
    - {joint: passive, length: 0.3, mass: 0.6255677234174437, com: 0.25569305436052964, inertia: 0.009970894693799519,
       viscous: 0.001, dry: 0.18849555921538758}

motion:                          # degrees, rest to rest
  start: [-90, 0]                # hanging down
  goal: [90, 0]                  # upright
  hold: 8.5                      # s after the motion: the run lasts the benchmark's 10 s

timing:
  T: 0.05                        # s: the feedforward's sample time
  m: 30                          # the swing-up lasts m T = 1.5 s
  a: 1
  m_S: 5                         # T_S = 10 ms: the controllers' sample time
  substeps: 5                    # RK4 steps of 2 ms in the controllers' model

controllers:
  el:
    mu: 1.0e-3                   # mu_EL
  no:
    mu: 0.01                     # mu_NO
    iterations: 10               # LM steps per sample
  lqr:                           # the holder: weights of the deviations from upright at rest
    q_position: 100.0
    q_velocity: 1.0
    r: 1.0

simulation:
  controllers: [no, no+lqr]
  success: swingup               # the benchmark's rule: the end effector above 0.9 (l1 + l2) to the end

perturbations:
  plant:
    substeps: 5                  # RK4 steps of dt = 2 ms in the plant
