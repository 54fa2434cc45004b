# A reference arm of the planner's tests: active passive passive passive joints, equal links
# (0.3 m, 1 kg, centre of mass mid-link, I = m l^2 / 12), acceleration input, horizontal plane.
name: four_link_three_passive
robot:
  kind: planar_arm
  input: acceleration
  links:
    - {joint: active, length: 0.3, mass: 1.0, com: 0.15, inertia: 0.0075, viscous: 0.01}
    - {joint: passive, length: 0.3, mass: 1.0, com: 0.15, inertia: 0.0075, viscous: 0.01}
    - {joint: passive, length: 0.3, mass: 1.0, com: 0.15, inertia: 0.0075, viscous: 0.01}
    - {joint: passive, length: 0.3, mass: 1.0, com: 0.15, inertia: 0.0075, viscous: 0.01}
motion:                          # degrees, rest to rest
  start: [0, 0, 0, 0]
  goal: [60, 0, 0, 0]
timing: {T: 0.384, m: 15, a: 2, m_S: 6}
controllers:
  el: {mu: 1.0e-3}
