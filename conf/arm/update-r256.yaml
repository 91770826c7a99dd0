# @package _global_
defaults:
  - /experiment: update
points_per_patch: 256
