# @package _global_
defaults:
  - /experiment: full
points_per_patch: 256
k: 50
