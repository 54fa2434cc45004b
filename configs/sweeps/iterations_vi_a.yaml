# NO's iteration budget p (LM steps per sample, the paper's "at most p
# iterations") on the 3-link VI-A motion with a -10 deg initial error of the
# first passive joint, which EL cannot correct (it diverges there): final error
# and compute time per sample against T_S = 32 ms. Run it with -j 1 for
# timing figures that no other process disturbs.
name: iterations_vi_a
base: ../paper_vi_a_3link.yaml
controllers: [no]
set:
  - "perturbations.initial_error=[0, -10, 0]"
axes:
  - key: controllers.no.iterations         # p
    values: [1, 2, 3, 5, 10, 20, 50, 100]
success:
  max_final_error: 1.0                      # deg, every joint
