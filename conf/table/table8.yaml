# @package _global_
# Table 8 (not in the paper): DeepFit variants that borrow one idea of each other learned family,
# alone and combined with the paper's two ideas, at r = 256, each tested against DeepFit (and, by
# `tested_against`, the offsets against the update, the re-weighted plane with top-k against it
# without, and the paper's method against each variant). The variants: Lenssen et al.'s
# iteratively re-weighted plane (+experiment=iterative), AdaFit's direct offsets
# (+experiment=offset_update) and a normal regressed from the global feature on ablate's kNN
# patches (+experiment=regression); their authors' releases are Table 1's columns. "DeepFit, jet
# order 1" fits DeepFit's weighted plane, so that the re-weighted plane's gain shows apart from the
# plane's. DeepFit and the paper's method (update + top-k) are the anchors. Columns as in table1.yaml.
table:
  title: "Table 8: DeepFit variants of the other families, with top-k and the update (r=256, against DeepFit)"
  seeds: [0, 1, 2, 3, 4]
  improvement_row: true
  columns:
    - {label: DeepFit, overrides: [+experiment=baseline]}
    - {label: +top-k, overrides: [+experiment=topk, k=50], baseline: DeepFit}
    - {label: +update, overrides: [+experiment=update], baseline: DeepFit}
    - {label: +offsets, overrides: [+experiment=offset_update], baseline: DeepFit, tested_against: [+update, +update+top-k]}
    - {label: +update+top-k, overrides: [+experiment=full, k=50], baseline: DeepFit}
    - {label: +offsets+top-k, overrides: [+experiment=offset_update, selection=topk, k=50], baseline: DeepFit,
       tested_against: [+update+top-k]}
    - {label: +re-weighted plane, overrides: [+experiment=iterative], baseline: DeepFit,
       tested_against: [+update+top-k, "DeepFit, jet order 1"]}
    - {label: +re-weighted plane+top-k, overrides: [+experiment=iterative, selection=topk, k=50], baseline: DeepFit,
       tested_against: [+re-weighted plane]}
    - {label: +regressed normal, overrides: [+experiment=regression], baseline: DeepFit, tested_against: [+update+top-k]}
    - {label: "DeepFit, jet order 1", overrides: [+experiment=baseline, jet_order=1], baseline: DeepFit}
