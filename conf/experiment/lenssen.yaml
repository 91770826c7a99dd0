# @package _global_
# Lenssen et al. as released (model/lenssen.py): no PointNet, its graph network on the k-NN graph
# inside each patch, its loss and RMSprop 5e-4 at a constant rate. The patch stays ablate's
# r = 256 (points_per_patch): every point's graph lies inside it, so r > fit.k_test (checked).
# Every remaining difference from the release: reports/notes.md, "Lenssen et al. as released".
defaults:
  - override /backbone: none
  - override /weighting: uniform
  - override /fit: lenssen
  - override /loss: lenssen
name: lenssen
optimizer:
  _target_: torch.optim.RMSprop
  lr: 5.0e-4
scheduler:
  milestones: []         # a constant rate: the release's one change, at epoch 151, sets 5e-4 again
run_name: r${points_per_patch}-s${seed}
