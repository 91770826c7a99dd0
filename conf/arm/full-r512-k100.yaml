# @package _global_
defaults:
  - /experiment: full
points_per_patch: 512
k: 100
