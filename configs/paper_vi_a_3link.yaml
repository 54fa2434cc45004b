# Paper section VI-A: extended-linearisation tracking control of the highly
# underactuated 3-link arm (Fig. 1(b): joint 1 active, joints 2 and 3 passive,
# horizontal plane, no brakes).
#
# The paper gives no robot parameters. These are CHOSEN, not the paper's: a
# plausible lab arm with links of 0.40, 0.35 and 0.30 m.
name: paper_vi_a_3link
description: >
  90 deg turn of link 1 with links 2 and 3 back at 0 deg, m = 15, m_S = 6,
  a = 2, mu_EL = 1e-3 (paper 1e-4; why: docs/reproduction.md); no initial error, the plant differs from the model.

robot:
  kind: planar_arm
  # Input mode: torque. The paper's feedforward misses the active joint by
  # 5.7 deg, which an acceleration-controlled joint would not; model mismatch
  # acting through the torque explains it.
  input: torque
  friction_smoothing: 0.05      # rad/s
  links:
    - {joint: active,  length: 0.40, mass: 2.0, com: 0.200, inertia: 0.0267, viscous: 0.05,  dry: 0.1}
    - {joint: passive, length: 0.35, mass: 1.0, com: 0.175, inertia: 0.0102, viscous: 0.002, dry: 0.005}
    - {joint: passive, length: 0.30, mass: 0.6, com: 0.150, inertia: 0.0045, viscous: 0.002, dry: 0.005}

motion:                          # degrees, rest to rest
  start: [0, 0, 0]
  goal: [90, 0, 0]

timing:
  T: 0.384                       # s (paper)
  m: 15                          # the motion lasts m T = 5.76 s
  a: 2                           # sub-interval T / a = 0.192 s
  m_S: 6                         # T_S = 0.032 s
  substeps: 4

controllers:
  # Paper: mu_EL = 1e-4. On this arm the weak singular values of S_j reach
  # 1e-9 and a gain direction with sigma ~ mu_EL gets |R| ~ 1 / (2 mu_EL);
  # with 1e-4 the EL tracking diverges under the mismatch below, and so it
  # does with 2e-3 (measured: docs/reproduction.md). 1e-3 is the working value here;
  # the paper's mu_EL is tied to its unstated robot and units.
  el:
    mu: 1.0e-3                   # mu_EL
    G: 0.0                       # dead-beat
  no:                            # the paper could not run NO on this arm; we can
    mu: 0.01                     # mu_NO
    iterations: 10               # LM iterations per sample (p)

perturbations:
  # Model mismatch (chosen): the real arm's outer links are 2 % heavier, all
  # joints have 20 % more viscous friction than the model knows, and the
  # motor has 0.01 N m of dry friction that the model lacks. Dry-friction
  # errors on the passive joints are left out: 0.0002 N m there already
  # makes EL diverge (measured), as stick-slip in an unactuated joint is
  # beyond what a linearisation about the ideal motion can correct.
  plant:
    scale: {mass: [1.0, 1.02, 1.02], inertia: [1.0, 1.02, 1.02], viscous: [1.2, 1.2, 1.2]}
    offset: {dry: [0.01, 0.0, 0.0]}
  seed: 0

reference:
  source: "paper section VI-A, Fig. 5"
  final_errors:                  # deg
    ff: [5.7, 38.5, 7.1]
    el: [1.9, -1.1, 1.8]
