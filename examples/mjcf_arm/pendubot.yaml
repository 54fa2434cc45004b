# A pendubot read from its MJCF (pendubot.xml, beside this file) through MuJoCo (pip install
# 'underact[mujoco]'), simulated on MuJoCo's own model of it: a swing of both links, rest to rest, from
# hanging (-90 deg: the plane's x axis is the model's -x, its y the model's up).
name: mjcf_pendubot
description: >
  A 30 deg swing of the shoulder with the elbow 20 deg back, FF, EL and NO on MuJoCo's plant
  with 2 % heavier links and a 2 deg initial error of the elbow.

robot:
  kind: mjcf
  file: pendubot.xml               # relative to this config
  input: torque
  input_limit: 6.0                 # N m

motion:                            # degrees, the arm's relative angles
  start: [-90, 0]
  goal: [-60, -20]

timing:
  T: 0.2                           # s
  m: 6                             # the motion lasts 1.2 s
  a: 2
  m_S: 5                           # T_S = 20 ms
  substeps: 4

controllers:
  el:
    mu: 1.0e-3
  no:
    mu: 0.01
    iterations: 10

perturbations:
  plant:
    engine: mujoco
    scale: {mass: 1.02, inertia: 1.02}
  initial_error: [0, 2]            # deg
  seed: 0
