# @package _global_
defaults:
  - /experiment: jet
neighbors: 18
