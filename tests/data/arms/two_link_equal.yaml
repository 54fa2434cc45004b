# A reference arm of the planner's tests: active passive joints, equal links
# (0.3 m, 1 kg, centre of mass mid-link, I = m l^2 / 12), acceleration input, horizontal plane.
name: two_link_equal
robot:
  kind: planar_arm
  input: acceleration
  links:
    - {joint: active, length: 0.3, mass: 1.0, com: 0.15, inertia: 0.0075, viscous: 0.01}
    - {joint: passive, length: 0.3, mass: 1.0, com: 0.15, inertia: 0.0075, viscous: 0.01}
motion:                          # degrees, rest to rest
  start: [0, 0]
  goal: [90, 45]
timing: {T: 0.384, m: 6, a: 2, m_S: 6}
controllers:
  el: {mu: 1.0e-3}
