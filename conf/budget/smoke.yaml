# @package _global_
# Seconds: for tests and CI. Proves the path runs, not that it learns.
budget:
  name: smoke
  description: "backbone width 0.125; 2 epochs of 8 patches per shape, batch 16; first 16 .pidx points per test shape"
backbone:
  width: 0.125
datamodule:
  patches_per_shape: 8
  batch_size: 16
  eval_points: 16
  val_patches_per_shape: 4
scheduler:
  milestones: ['${times:1,${train_scale}}']
trainer:
  max_epochs: ${times:2,${train_scale}}
  log_every_n_steps: 1
figures:
  shapes: []   # seconds: no pictures (tests ask for them)
