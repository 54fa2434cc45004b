# Region of convergence of EL, NO and the tracking NMPC peer (CasADi/IPOPT, controllers.nmpc of the
# base config) on the 2-link VI-B motion: initial errors of both joints on a 7 x 7 grid, in degrees.
# Needs the casadi extra.
name: roc_vi_b_peers
base: ../paper_vi_b_2link.yaml
controllers: [el, no, nmpc]
axes:
  - key: perturbations.initial_error.0      # e1(0) [deg]
    linspace: {start: -30, stop: 30, num: 7}
  - key: perturbations.initial_error.1      # e2(0) [deg]
    linspace: {start: -30, stop: 30, num: 7}
success:
  max_final_error: 2.0                      # deg, every joint
