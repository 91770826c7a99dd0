# @package _global_
# deepfit_release, and the weight head's first layer started as DeepFit's release starts it: one
# layer over the 1088 = 1024 + 64 inputs (uniform bound 1/sqrt(1088) for every column), where
# ablate's split layers start with 1/sqrt(1024) and 1/sqrt(64) (model/weighting.py). A new file so
# that +experiment=deepfit_release keeps its recorded runs' start (Table 6).
defaults:
  - deepfit_release
  - _self_
name: deepfit_release_init
weighting:
  init: joint
