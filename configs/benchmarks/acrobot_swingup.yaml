# The double-pendulum benchmark's acrobot swing-up: hanging down to upright, then balanced, 10 s.
#
# The setting of the benchmark's simulation leaderboard v2 (dfki-ric-underactuated-lab/double_pendulum,
# leaderboard/acrobot/simulation_v2/sim_parameters.py): the hardware-identified model of design C.1,
# model 1.0, torque limit 6 N m on the elbow (0 on the shoulder), damping, Coulomb friction and motor
# inertia 0, g = 9.81, the plant integrated by RK4 at dt = 2 ms, from rest hanging down to rest upright.
# Score a run with `underact score`; docs/benchmark.md compares ours with the published entries.
name: acrobot_swingup
description: >
  Benchmark acrobot: swing-up in 2 s, held upright 8 s; a smooth feedforward (first-order hold with knots every
  10 ms, weighted objective on the input, its rate and the joint velocities, from a search of 40 values; the
  swing-up's length m T and the weights chosen for the best score), NO or EL tracking it at the plant's 2 ms, LQR
  (no+lqr) or NO itself holding the goal.

robot:
  kind: planar_arm
  gravity: 9.81                  # m/s^2
  input: torque
  input_limit: 6.0               # N m, the elbow's (the shoulder is passive)
  # Their inertias I1 = 0.031887, I2 = 0.05 kg m^2 are about the joints; ours about the centres of mass:
  # I - m r^2. Their q = 0 hangs down; ours is measured from the horizontal (hanging: q1 = -90 deg).
  links:
    - {joint: passive, length: 0.2, mass: 0.5234602302310271, com: 0.2,                 inertia: 0.010948790382272026}
    - {joint: active,  length: 0.3, mass: 0.6255677234174437, com: 0.25569305436052964, inertia: 0.009970894693799519}

motion:                          # degrees, rest to rest
  start: [-90, 0]                # hanging down
  goal: [90, 0]                  # upright
  hold: 8.0                      # s after the motion: the run lasts the benchmark's 10 s

timing:
  T: 0.01                        # s: the feedforward's knots
  m: 200                         # the swing-up lasts m T = 2 s
  a: 1
  m_S: 5                         # T_S = 2 ms: the controllers' sample time, the plant's step
  substeps: 1                    # one RK4 step of 2 ms in the controllers' model
  input_hold: first              # the input linear from knot to knot, the last to the upright's (zero) torque

planning:                        # the objective sum (u'R u + du'R_d du + qdot'Q qdot) T_S; docs/benchmark.md
  weight_input: 30.0             # R [1/(N^2 m^2 s)]: the benchmark's torque cost
  weight_rate: 0.1               # R_d [s/(N^2 m^2)]: its torque smoothness
  weight_velocity: 3.0           # Q [s/rad^2]: its velocity cost
  search_values: 40              # the search plans 40 values held 50 ms each, the weighted problem the 200 knots
  stall_decrease: 0              # no attempt stopped as stalled: the search's multiple-shooting attempts reach
  max_iterations: 600            # the goal only in their later iterations (at the defaults none does in 2 s)
  kkt_iterations: 300            # the search's minimum-norm iterations to a KKT point (the default 50 stop short)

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
  controllers: [ff, el, no, el+lqr, no+lqr]
  success: swingup               # the benchmark's rule: the end effector above 0.9 (l1 + l2) to the end

perturbations:
  plant:
    substeps: 1                  # one RK4 step of dt = 2 ms per sample in the plant, as the benchmark's
