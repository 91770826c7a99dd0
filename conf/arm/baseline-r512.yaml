# @package _global_
defaults:
  - /experiment: baseline
points_per_patch: 512
