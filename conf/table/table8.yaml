# @package _global_
# Table 8 (not in the paper): the other learned families combined with the paper's two ideas, at
# r = 256, each tested against DeepFit (and, by `tested_against`, the offsets against the update and
# the iterative fit with top-k against it without). Top-k (k = 50) on Lenssen et al.'s iterative fit, and the
# paper's neighbour-difference update against AdaFit's direct offsets, alone and under the same
# top-k and jet: are the paper's gains specific to DeepFit's weighting, or general? DeepFit and the
# paper's method (update + top-k) are the anchors. Columns as in table1.yaml.
table:
  title: "Table 8: the learned families with top-k and the update (r=256, against DeepFit)"
  seeds: [0, 1, 2, 3, 4]
  improvement_row: true
  columns:
    - {label: DeepFit, overrides: [+experiment=baseline]}
    - {label: +top-k, overrides: [+experiment=topk, k=50], baseline: DeepFit}
    - {label: +update, overrides: [+experiment=update], baseline: DeepFit}
    - {label: +offsets, overrides: [+experiment=offset_update], baseline: DeepFit, tested_against: [+update]}
    - {label: +update+top-k, overrides: [+experiment=full, k=50], baseline: DeepFit}
    - {label: +offsets+top-k, overrides: [+experiment=offset_update, selection=topk, k=50], baseline: DeepFit,
       tested_against: [+update+top-k]}
    - {label: iterative, overrides: [+experiment=iterative], baseline: DeepFit}
    - {label: iterative+top-k, overrides: [+experiment=iterative, selection=topk, k=50], baseline: DeepFit,
       tested_against: [iterative]}
