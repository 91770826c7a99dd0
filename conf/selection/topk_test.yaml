# Top-k at test time only: train on all r points, fit the k largest weights in validation and test.
defaults:
  - topk
in_training: false
