# Paper section VI-B: nonlinear online optimisation on the 2-link arm
# (Fig. 1(a): joint 1 active, joint 2 passive, horizontal plane).
#
# The paper gives no robot parameters. These are CHOSEN, not the paper's: a
# plausible lab arm (two 0.4 m aluminium links, the second lighter).
name: paper_vi_b_2link
description: >
  90 deg turn of link 1 and 45 deg turn of link 2, m = m_S = 6, a = 2,
  mu_EL = 3e-2 (paper 1e-6; why: docs/reproduction.md), mu_NO = 0.01, initial error e2(0) = -20 deg.

robot:
  kind: planar_arm
  # Input mode: acceleration. The paper's feedforward leaves the active joint
  # almost exact (e1 = 0.1 deg) despite a 20 deg error on the passive joint,
  # as an acceleration-controlled (inner-loop servoed) joint would; under
  # torque input the passive error would disturb joint 1 as well.
  input: acceleration
  friction_smoothing: 0.05      # rad/s
  links:
    - {joint: active,  length: 0.4, mass: 2.0, com: 0.2, inertia: 0.0267, viscous: 0.05,  dry: 0.1}
    - {joint: passive, length: 0.4, mass: 1.0, com: 0.2, inertia: 0.0133, viscous: 0.002, dry: 0.005}

motion:                          # degrees, rest to rest
  start: [0, 0]
  goal: [90, 45]

timing:
  T: 0.384                       # s, feedforward sample time (paper)
  m: 6                           # feedforward values: the motion lasts m T = 2.304 s
  a: 2                           # sub-intervals per T: each T / a = 0.192 s
  m_S: 6                         # controller samples per sub-interval: T_S = 0.032 s
  substeps: 4                    # RK4 steps per T_S in the controller's model

controllers:
  # Paper: mu_EL = 1e-6. On this arm S_0 has singular values down to 4.5e-6,
  # so with 1e-6 R_0 reaches 1e5 and the EL answers the 20 deg error with
  # 1.6e4 rad/s^2 and diverges, even from a 0.1 deg error (measured:
  # docs/reproduction.md). The regularisation that matters is mu_EL against the weak
  # singular values of S_j, which depend on the robot and on units the paper
  # does not give; 3e-2 gives EL the paper's behaviour (large errors on both
  # joints). NO starts from eq. (19) with these gains, or from u_hat when that
  # is closer (see ShrinkingHorizonNO).
  el:
    mu: 3.0e-2                   # mu_EL
    G: 0.0                       # dead-beat
  no:
    mu: 0.01                     # mu_NO
    iterations: 10               # LM iterations per sample (p)
    damping: adaptive            # Marquardt's mu from mu_NO; "fixed" is the paper's LM

perturbations:
  initial_error: [0, -20]        # deg (paper: e1(0) = 0, e2(0) = -20 deg)
  seed: 0

reference:
  source: "paper section VI-B, Fig. 6"
  final_errors:                  # deg
    ff: [0.1, 48.9]
    el: [22.9, 17.1]
    no: [1.3, 0.2]
