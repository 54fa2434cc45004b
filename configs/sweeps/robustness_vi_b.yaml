# Robustness of EL, NO and the tracking NMPC peer (CasADi/IPOPT; needs the casadi extra) on the 2-link VI-B
# motion, one lab perturbation at a time (combine: each), the others as the base config has them (none):
# encoder resolution, the velocity estimate's low-pass cutoff, measurement and input delay, noise on the
# applied input, and pushes of the passive joint. T_S = 32 ms; the plant's grid is T_S / 16 = 2 ms.
name: robustness_vi_b
base: ../paper_vi_b_2link.yaml
controllers: [el, no, nmpc]
combine: each
axes:
  - key: perturbations.encoder.counts_per_rev   # counts per revolution
    values: [16, 64, 256, 1024, 4096, 16384]
  - key: perturbations.velocity.cutoff          # Hz; the estimate: the filtered difference of the positions
    values: [1, 2, 4, 8, 12, 15]
    set: [perturbations.velocity.estimate=filtered]
  - key: perturbations.delay.measurement        # s
    values: [0.0, 0.002, 0.004, 0.008, 0.016, 0.032]
  - key: perturbations.delay.input              # s
    values: [0.0, 0.002, 0.004, 0.008, 0.016, 0.032]
  - key: perturbations.torque_noise             # rad/s^2 (VI-B's input is the active joint's acceleration)
    values: [0.0, 0.5, 1.0, 2.0, 4.0, 8.0]
  - key: perturbations.pushes.amplitude         # N m, three pushes of the passive joint of 20-50 ms
    values: [0.0, 0.05, 0.1, 0.2, 0.4, 0.8]
    set: ["perturbations.pushes.count=[0, 3]"]
success:
  max_final_error: 2.0                          # deg, every joint
