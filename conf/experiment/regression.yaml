# @package _global_
# PCPNet's idea on ablate's backbone: the normal regressed from the global feature, no weights,
# no fit, PCPNet's unoriented loss. Patches are ablate's r nearest neighbours (kNN), not PCPNet's
# radius patches (0.05 of the bounding-box diagonal, 500 points).
defaults:
  - override /weighting: uniform
  - override /fit: regression
  - override /loss: pcpnet
name: regression
run_name: r${points_per_patch}-s${seed}
