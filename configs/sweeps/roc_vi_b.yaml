# Region of convergence of EL and NO on the 2-link VI-B motion (paper section
# VI-B claims that NO's shrinking horizon enlarges it): initial errors of both
# joints on an 11 x 11 grid, in degrees.
name: roc_vi_b
base: ../paper_vi_b_2link.yaml
controllers: [el, no]
axes:
  - key: perturbations.initial_error.0      # e1(0) [deg]
    linspace: {start: -30, stop: 30, num: 11}
  - key: perturbations.initial_error.1      # e2(0) [deg]
    linspace: {start: -30, stop: 30, num: 11}
success:
  max_final_error: 2.0                      # deg, every joint
