# @package _global_
defaults:
  - /experiment: pca
neighbors: 112
