# @package _global_
# PCPNet as released (paulguerrero/pcpnet, train_pcpnet.py defaults, single-scale model): ball
# patches of at most 500 points within 0.05 of the bounding-box diagonal, zero-padded, offsets
# divided by the radius, no PCA (datamodule.ball.pca=true: PCPNet's --use_pca); the normal
# regressed from the global feature (fit=regression); the ms_euclidean loss on the raw output;
# SGD at lr 1e-4, momentum 0.9, no LR steps; the transformers' output layers at PyTorch's init;
# training patches drawn from all clouds together (its RandomPointcloudPatchSampler).
# Differences that remain: reports/notes.md, "PCPNet as released".
defaults:
  - override /weighting: uniform
  - override /fit: regression
  - override /loss: pcpnet_release
name: pcpnet
backbone:
  stn_init: default       # the transformers' output layers at PyTorch's init, plus the identity (pcpnet.py)
points_per_patch: 500     # the most points of a patch (PCPNet's points_per_patch)
datamodule:
  ball:
    radius: 0.05
    pca: false
  draws: pooled
optimizer:
  _target_: torch.optim.SGD
  lr: 1.0e-4
  momentum: 0.9
scheduler:
  milestones: []          # the release's MultiStepLR has none: a constant rate
run_name: ball${oc.select:datamodule.ball.radius,none}-r${points_per_patch}-s${seed}  # select: a bad ball is refused by the checks, not by the folder name
