# @package _global_
defaults:
  - /experiment: topk
points_per_patch: 512
k: 100
