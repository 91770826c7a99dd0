# @package _global_
# The paper's text where ablate's baseline (DeepFit's training) differs from it: the loss as printed
# (Sec. IV-F: factors 1, L_reg a Frobenius norm), weights sigmoid(h) without DeepFit's 0.01
# (Sec. IV-B) and "batch size 48 and base learning rate 0.1" with Adam (Sec. V-A). README:
# "Differences from the paper's text". With the paper's method: selection=topk update=pointwise k=50.
defaults:
  - override /loss: paper_text
  - override /weighting: paper_text
name: paper_text
datamodule:
  batch_size: 48
optimizer:
  lr: 0.1
