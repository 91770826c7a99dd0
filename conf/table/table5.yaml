# @package _global_
# Table 5 (not in the paper): one component at a time against DeepFit at r = 256: uniform weights
# from the same backbone, the point update's neighbourhood m, and top-k (k = 50) at test time only
# against top-k in training and test (the paper's Fig. 4 claim). Columns as in table1.yaml.
# Its seeds are a rule (ablate.report.table_file.SeedRule): two at least, then one more per round to each column
# whose gain over DeepFit is not yet settled in sign, up to five.
table:
  title: "Table 5: components one at a time (r=256, against DeepFit)"
  seeds: {min: 2, max: 5, until: sign}
  columns:
    - {label: DeepFit, overrides: [+experiment=baseline]}
    - {label: uniform weights, overrides: [+experiment=baseline, weighting=uniform], baseline: DeepFit}
    - {label: update m=8, overrides: [+experiment=update, update_neighbors=8], baseline: DeepFit}
    - {label: update m=16, overrides: [+experiment=update, update_neighbors=16], baseline: DeepFit}
    - {label: update m=32, overrides: [+experiment=update, update_neighbors=32], baseline: DeepFit}
    - {label: top-k test only, overrides: [+experiment=baseline, selection=topk_test, k=50], baseline: DeepFit}
    - {label: top-k train+test, overrides: [+experiment=topk, k=50], baseline: DeepFit}
