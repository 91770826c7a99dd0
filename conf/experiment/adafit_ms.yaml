# @package _global_
# AdaFit as released, its headline multi-scale model (models/AdaFit_multi_scale.py,
# run_AdaFit_single_experiment_multi_scale.py): adafit on 700-point patches, the Cascaded Scale
# Aggregation keeping the nearest 350 then 175 in the encoder and both transformers (the weights,
# offsets and fit are those of the 175), and the release's learning rate.
defaults:
  - adafit
  - _self_
name: adafit_ms
points_per_patch: 700
backbone:
  scales: [350, 175]
optimizer:
  lr: 5.0e-4
