# @package _global_
defaults:
  - /experiment: topk
points_per_patch: 256
k: 100
