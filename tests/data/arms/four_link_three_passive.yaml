# A reference arm of the planner's tests: the 3-link arm of configs/paper_vi_a_3link.yaml with a fourth,
# passive link (0.25 m, 0.4 kg) at its tip: active passive passive passive joints, torque input, viscous
# and smoothed dry friction, horizontal plane. Its 60 deg turn of joint 1 is a hard plan: the first
# attempts end in a local minimum of the residual and the wide search is needed.
name: four_link_three_passive
robot:
  kind: planar_arm
  input: torque
  friction_smoothing: 0.05      # rad/s
  links:
    - {joint: active,  length: 0.40, mass: 2.0, com: 0.200, inertia: 0.0267, viscous: 0.05,  dry: 0.1}
    - {joint: passive, length: 0.35, mass: 1.0, com: 0.175, inertia: 0.0102, viscous: 0.002, dry: 0.005}
    - {joint: passive, length: 0.30, mass: 0.6, com: 0.150, inertia: 0.0045, viscous: 0.002, dry: 0.005}
    - {joint: passive, length: 0.25, mass: 0.4, com: 0.125, inertia: 0.0021, viscous: 0.002, dry: 0.005}
motion:                          # degrees, rest to rest
  start: [0, 0, 0, 0]
  goal: [60, 0, 0, 0]
timing: {T: 0.384, m: 15, a: 2, m_S: 6, substeps: 4}
controllers:
  el: {mu: 1.0e-3}
