# @package _global_
# DeepFit + the point-wise position update (Sec. IV-D).
defaults:
  - override /update: pointwise
name: update
