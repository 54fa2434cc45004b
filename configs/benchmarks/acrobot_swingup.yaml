# The double-pendulum benchmark's acrobot swing-up: hanging down to upright, then balanced, 10 s.
#
# The setting of the benchmark's simulation leaderboard v2 (dfki-ric-underactuated-lab/double_pendulum,
# leaderboard/acrobot/simulation_v2/sim_parameters.py): the hardware-identified model of design C.1,
# model 1.0, torque limit 6 N m on the elbow (0 on the shoulder), damping, Coulomb friction and motor
# inertia 0, g = 9.81, the plant integrated by RK4 at dt = 2 ms, from rest hanging down to rest upright.
# Score a run with `underact score`; docs/benchmark.md compares ours with the published entries.
name: acrobot_swingup
description: >
  Benchmark acrobot: swing-up in 2.5 s, held upright 7.5 s; the paper's minimum-norm feedforward at T = 50 ms
  (the swing-up's length m T chosen for the best score; in 2 s planning finds none), NO tracking it, LQR (no+lqr) or NO
  itself holding the goal.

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
  hold: 7.5                      # s after the motion: the run lasts the benchmark's 10 s

timing:
  T: 0.05                        # s: the feedforward's sample time
  m: 50                          # the swing-up lasts m T = 2.5 s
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

planning:
  kkt_iterations: 300            # the minimum-norm iterations a swing-up takes (the default 50 stop short of a
                                 # KKT point: a plan of 1.6 times the norm, a score of 0.21 against 0.35)

simulation:
  controllers: [ff, el, no, el+lqr, no+lqr]
  success: swingup               # the benchmark's rule: the end effector above 0.9 (l1 + l2) to the end

perturbations:
  plant:
    substeps: 5                  # RK4 steps of dt = 2 ms in the plant, as the benchmark's
