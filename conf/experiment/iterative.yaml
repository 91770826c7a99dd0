# @package _global_
# Lenssen et al.'s idea on ablate's backbone: DeepFit's weights start an iteratively re-weighted
# PCA plane fit; the sin loss on every iteration's normal, each weighing the same (Lenssen et al.).
defaults:
  - override /fit: iterative
  - override /loss: sin
name: iterative
loss:
  iterations: 1.0
run_name: r${points_per_patch}-k${k}-s${seed}
