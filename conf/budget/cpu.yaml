# @package _global_
# One experiment on the mesh benchmark in about 1.5 (r = 256, quiet: 94 s measured) to 5 (r = 512) minutes on 2 CPU cores.
# What it changes against the paper budget, and nothing else:
budget:
  name: cpu
  description: "backbone width 0.25; 12 epochs of 64 patches per shape, batch 64, LR steps at 8 / 11 (times train_scale); first 250 .pidx points per test shape"
backbone:
  width: 0.25
datamodule:
  patches_per_shape: 64
  batch_size: 64
  eval_points: 250
  val_patches_per_shape: 16
scheduler:
  milestones: ['${times:8,${train_scale}}', '${times:11,${train_scale}}']
trainer:
  max_epochs: ${times:12,${train_scale}}
