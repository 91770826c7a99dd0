# @package _global_
# Classic PCA: no network, uniform weights over the query and its `neighbors` nearest points.
defaults:
  - override /backbone: none
  - override /weighting: uniform
  - override /fit: pca
name: pca
learned: false
points_per_patch: ${plus:${neighbors},1}
run_name: n${neighbors}
