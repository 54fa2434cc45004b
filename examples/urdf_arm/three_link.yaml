# A 3-link arm read from its URDF (three_link.urdf, beside this file): the shoulder driven, elbow and wrist
# passive, in the horizontal plane. The paper's section VI-A motion on it: a 90 deg turn of link 1 with the
# passive links back at rest along it. `underact robot examples/urdf_arm/three_link.urdf` shows the planar
# parameters read from the file; the angles below are the arm's (the URDF's elbow angle is q2 - 10 deg).
name: urdf_three_link
description: >
  VI-A's rest-to-rest motion on a URDF arm with off-axis centres of mass and a lumped encoder;
  FF, EL and NO on a plant with 2 % heavier passive links.

robot:
  kind: urdf
  file: three_link.urdf           # relative to this config
  input: torque

motion:                            # degrees, the arm's relative angles
  start: [0, 0, 0]
  goal: [90, 0, 0]

timing:
  T: 0.384                         # s
  m: 15                            # the motion lasts m T = 5.76 s
  a: 2
  m_S: 6                           # T_S = 0.032 s
  substeps: 4

controllers:
  el:
    mu: 1.0e-3
  no:
    mu: 0.01
    iterations: 10

perturbations:
  plant:
    scale: {mass: [1.0, 1.02, 1.02], inertia: [1.0, 1.02, 1.02]}
  initial_error: [0, 1, -1]        # deg
  seed: 0
