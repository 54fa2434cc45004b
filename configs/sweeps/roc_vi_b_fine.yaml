# Region of convergence of EL and NO on the 2-link VI-B motion, finely: initial
# errors of both joints on a 100 x 100 grid, in degrees (10,000 closed loops per
# controller; the grid of bench/bench_limits.py).
name: roc_vi_b_fine
base: ../paper_vi_b_2link.yaml
controllers: [el, no]
axes:
  - key: perturbations.initial_error.0      # e1(0) [deg]
    linspace: {start: -30, stop: 30, num: 100}
  - key: perturbations.initial_error.1      # e2(0) [deg]
    linspace: {start: -30, stop: 30, num: 100}
success:
  max_final_error: 2.0                      # deg, every joint
