# @package _global_
# DeepFit as its released code trains it (sitzikbs/DeepFit): the released loss, the stricter
# weight fallback, PyTorch's initialisation of the transformers' output layers, Adam's weight
# decay and patch centres drawn from all clouds together. README: "Differences from DeepFit's release".
defaults:
  - override /loss: deepfit_release
name: deepfit_release
backbone:
  stn_init: default
fit:
  fallback_count: 19        # the release keeps learned weights when more than 18 exceed 1e-3
optimizer:
  weight_decay: 1.0e-7
datamodule:
  draws: pooled
