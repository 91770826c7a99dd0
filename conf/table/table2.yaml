# @package _global_
# Table 2: top-k values; k = r is the baseline (no selection). Columns as in table1.yaml.
table:
  title: "Table 2: top-k selection (k = r: no selection)"
  seeds: [0, 1]
  columns:
    - {label: r=256 k=30, overrides: [+experiment=topk, points_per_patch=256, k=30], baseline: r=256 k=256,
       paper: [6.45, 9.63, 16.91, 22.63, 6.76, 7.24, 11.60]}
    - {label: r=256 k=50, overrides: [+experiment=topk, points_per_patch=256, k=50], baseline: r=256 k=256,
       paper: [5.48, 9.19, 16.87, 23.29, 6.27, 6.38, 11.25]}
    - {label: r=256 k=100, overrides: [+experiment=topk, points_per_patch=256, k=100], baseline: r=256 k=256,
       paper: [5.73, 9.02, 16.79, 23.08, 6.52, 6.78, 11.32]}
    - {label: r=256 k=150, overrides: [+experiment=topk, points_per_patch=256, k=150], baseline: r=256 k=256,
       paper: [5.80, 8.98, 16.80, 23.18, 6.58, 6.96, 11.38]}
    - {label: r=256 k=256, overrides: [+experiment=baseline, points_per_patch=256],
       paper: [6.51, 9.21, 16.72, 23.12, 7.31, 7.92, 11.80]}
    - {label: r=512 k=50, overrides: [+experiment=topk, points_per_patch=512, k=50], baseline: r=512 k=512,
       paper: [6.19, 9.31, 16.71, 22.30, 6.58, 7.00, 11.35]}
    - {label: r=512 k=100, overrides: [+experiment=topk, points_per_patch=512, k=100], baseline: r=512 k=512,
       paper: [6.07, 9.18, 16.57, 22.12, 6.45, 6.86, 11.21]}
    - {label: r=512 k=150, overrides: [+experiment=topk, points_per_patch=512, k=150], baseline: r=512 k=512,
       paper: [6.27, 9.19, 16.51, 22.13, 6.68, 7.00, 11.30]}
    - {label: r=512 k=512, overrides: [+experiment=baseline, points_per_patch=512],
       paper: [7.19, 9.40, 16.25, 21.77, 7.86, 8.80, 11.88]}
