# The regularisation parameters on the VI-B motion: final errors of EL and NO
# against mu_EL (which also sets NO's initial value, eq. 19), from the paper's
# 1e-6 to 1e-1.
name: mu_vi_b
base: ../paper_vi_b_2link.yaml
controllers: [el, no]
axes:
  - key: controllers.el.mu                  # mu_EL
    logspace: {start: 1.0e-6, stop: 1.0e-1, num: 11}
success:
  max_final_error: 2.0
