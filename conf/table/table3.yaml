# @package _global_
# Table 3: baseline, + update, + top-k, + update + top-k, at r = 256 and 512. Columns as in
# table1.yaml; `paper_improvement`: the paper's "improv." row (%, Average against the baseline).
# The paper prints "256 +update+top-k" Stripes as 6.29 here and 6.28 in Table 1: each keeps its own.
table:
  title: "Table 3: ablation (top-k with k=50 for r=256, k=100 for r=512)"
  seeds: [0, 1, 2, 3, 4]
  improvement_row: true
  columns:
    - {label: 256 baseline, overrides: [+experiment=baseline, points_per_patch=256],
       paper: [6.51, 9.21, 16.72, 23.12, 7.31, 7.92, 11.80]}
    - {label: 256 +update, overrides: [+experiment=update, points_per_patch=256], baseline: 256 baseline,
       paper: [5.86, 9.19, 16.73, 22.90, 6.64, 6.94, 11.37], paper_improvement: 3.64}
    - {label: 256 +top-k, overrides: [+experiment=topk, points_per_patch=256, k=50], baseline: 256 baseline,
       paper: [5.48, 9.19, 16.87, 23.29, 6.27, 6.38, 11.25], paper_improvement: 4.66}
    - {label: 256 +update+top-k, overrides: [+experiment=full, points_per_patch=256, k=50], baseline: 256 baseline,
       paper: [5.33, 9.21, 16.95, 23.19, 6.16, 6.29, 11.18], paper_improvement: 5.25}
    - {label: 512 baseline, overrides: [+experiment=baseline, points_per_patch=512],
       paper: [7.19, 9.40, 16.25, 21.77, 7.86, 8.80, 11.88]}
    - {label: 512 +update, overrides: [+experiment=update, points_per_patch=512], baseline: 512 baseline,
       paper: [6.33, 9.31, 16.37, 21.85, 6.76, 7.56, 11.36], paper_improvement: 4.38}
    - {label: 512 +top-k, overrides: [+experiment=topk, points_per_patch=512, k=100], baseline: 512 baseline,
       paper: [6.07, 9.18, 16.57, 22.12, 6.45, 6.86, 11.21], paper_improvement: 5.64}
    - {label: 512 +update+top-k, overrides: [+experiment=full, points_per_patch=512, k=100], baseline: 512 baseline,
       paper: [5.90, 9.10, 16.50, 22.08, 6.40, 6.79, 11.13], paper_improvement: 6.31}
