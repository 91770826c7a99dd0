# @package _global_
defaults:
  - /experiment: jet
neighbors: 450
