# @package _global_
# AdaFit as released, single scale (Runsong123/AdaFit, models/AdaFit_single_scale.py): DeepFit as
# released (+experiment=deepfit_release) with offsets from the weight head's last hidden layer, the
# query point held fixed, and 0.1 MSE(offset, 0) added to the loss. What still differs from the
# release: reports/notes.md, "AdaFit as released".
defaults:
  - deepfit_release
  - override /update: head_offset
  - _self_
name: adafit
loss:
  offset: 0.1
