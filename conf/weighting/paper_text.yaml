# The paper's weights (Zhou et al. Sec. IV-B, Eq. 1): w = sigmoid(h), without DeepFit's 0.01 offset.
defaults:
  - deepfit
  - _self_
offset: 0.0
