# A cart-pole rest-to-rest transfer (not in the paper, which notes the approach
# applies to it): move the cart 0.5 m with the pendulum hanging down at the
# start and the end, without residual swing. Parameters are chosen.
name: cart_pole_transfer
description: Cart moves 0.5 m in 1.6 s; pendulum (phi from upright) hangs at 180 deg throughout the rests.

robot:
  kind: cart_pole
  input: acceleration            # a servoed cart: u is the cart acceleration [m/s^2]
  cart_mass: 1.0                 # kg
  pole_mass: 0.3                 # kg
  pole_com: 0.25                 # m, pivot to centre of mass
  pole_inertia: 0.006            # kg m^2 about the centre of mass
  pole_length: 0.5               # m (drawing)
  gravity: 9.81                  # m/s^2
  cart_viscous: 0.1              # N s/m
  cart_dry: 0.2                  # N
  pole_viscous: 0.002            # N m s/rad
  pole_dry: 0.01                 # N m
  friction_smoothing: 0.05

motion:                          # cart position in m, pole angle in deg
  start: [0.0, 180]
  goal: [0.5, 180]

timing:
  T: 0.2
  m: 8
  a: 2
  m_S: 5                         # T_S = 0.02 s
  substeps: 4

controllers:
  el:
    mu: 1.0e-4                   # mu_EL
  no:
    mu: 0.01                     # mu_NO
    iterations: 10

perturbations:
  # Chosen: the pendulum starts 5 deg off (pushed), and the real pole is 10 %
  # heavier, its centre of mass 5 % further out, its pivot friction twice what
  # the model knows. The cart's mass and friction do not matter here: the
  # input is its acceleration.
  initial_error: [0.0, 5.0]      # m, deg
  plant:
    scale: {mass: [1.0, 1.1], com: [1.0, 1.05], dry: [1.0, 2.0]}
  seed: 0
