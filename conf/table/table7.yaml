# @package _global_
# Table 7 (not in the paper): the paper's two ideas as training grows. budget=cpu's training at
# 1x, 4x and 16x (train_scale: its epochs and LR milestones times N, nothing else), r = 256, and
# r = 512 for the baseline and the update at 1x and 4x. Each column is tested against the
# baseline of its own training length. Columns as in table1.yaml. The figure table7_gain plots each
# method's gain over its baseline against the training length: `series` is a column's line, `x` its
# train_scale (the baselines are no points: the gain is against them).
table:
  title: "Table 7: the gains as training grows (budget=cpu's epochs x1, x4, x16)"
  seeds: [0, 1, 2, 3, 4]
  x_label: "training length (x budget=cpu's epochs)"
  x_log: true
  x_suffix: x
  columns:
    - {label: 256 baseline x1, overrides: [+experiment=baseline, points_per_patch=256, train_scale=1]}
    - {label: 256 +update x1, overrides: [+experiment=update, points_per_patch=256, train_scale=1], baseline: 256 baseline x1, series: 256 +update, x: 1}
    - {label: 256 +top-k x1, overrides: [+experiment=topk, points_per_patch=256, k=50, train_scale=1], baseline: 256 baseline x1, series: 256 +top-k, x: 1}
    - {label: 256 +update+top-k x1, overrides: [+experiment=full, points_per_patch=256, k=50, train_scale=1], baseline: 256 baseline x1, series: 256 +update+top-k, x: 1}
    - {label: 256 baseline x4, overrides: [+experiment=baseline, points_per_patch=256, train_scale=4]}
    - {label: 256 +update x4, overrides: [+experiment=update, points_per_patch=256, train_scale=4], baseline: 256 baseline x4, series: 256 +update, x: 4}
    - {label: 256 +top-k x4, overrides: [+experiment=topk, points_per_patch=256, k=50, train_scale=4], baseline: 256 baseline x4, series: 256 +top-k, x: 4}
    - {label: 256 +update+top-k x4, overrides: [+experiment=full, points_per_patch=256, k=50, train_scale=4], baseline: 256 baseline x4, series: 256 +update+top-k, x: 4}
    - {label: 256 baseline x16, overrides: [+experiment=baseline, points_per_patch=256, train_scale=16]}
    - {label: 256 +update x16, overrides: [+experiment=update, points_per_patch=256, train_scale=16], baseline: 256 baseline x16, series: 256 +update, x: 16}
    - {label: 256 +top-k x16, overrides: [+experiment=topk, points_per_patch=256, k=50, train_scale=16], baseline: 256 baseline x16, series: 256 +top-k, x: 16}
    - {label: 256 +update+top-k x16, overrides: [+experiment=full, points_per_patch=256, k=50, train_scale=16], baseline: 256 baseline x16, series: 256 +update+top-k, x: 16}
    - {label: 512 baseline x1, overrides: [+experiment=baseline, points_per_patch=512, train_scale=1]}
    - {label: 512 +update x1, overrides: [+experiment=update, points_per_patch=512, train_scale=1], baseline: 512 baseline x1, series: 512 +update, x: 1}
    - {label: 512 baseline x4, overrides: [+experiment=baseline, points_per_patch=512, train_scale=4]}
    - {label: 512 +update x4, overrides: [+experiment=update, points_per_patch=512, train_scale=4], baseline: 512 baseline x4, series: 512 +update, x: 4}
