# Monte Carlo robustness of FF, EL and NO on the 3-link VI-A motion: 60 plants
# whose outer-link masses and inertias, joint viscous friction and motor dry
# friction are drawn around the shipped mismatch (seeded, reproducible).
name: mismatch_vi_a
base: ../paper_vi_a_3link.yaml
controllers: [ff, el, no]            # the issue asks FF vs EL; NO shows what EL cannot do
random:
  samples: 60
  seed: 1
  keys:
    - {key: perturbations.plant.scale.mass.1, uniform: [0.98, 1.06]}
    - {key: perturbations.plant.scale.mass.2, uniform: [0.98, 1.06]}
    - {key: perturbations.plant.scale.inertia.1, uniform: [0.98, 1.06]}
    - {key: perturbations.plant.scale.inertia.2, uniform: [0.98, 1.06]}
    - {key: perturbations.plant.scale.viscous.0, log_uniform: [0.8, 1.5]}
    - {key: perturbations.plant.scale.viscous.1, log_uniform: [0.8, 1.5]}
    - {key: perturbations.plant.offset.dry.0, normal: [0.01, 0.003]}
success:
  max_final_error: 3.0                      # deg, every joint
