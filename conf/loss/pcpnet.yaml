# PCPNet's unoriented normal loss (paulguerrero/pcpnet, train_pcpnet.py, ms_euclidean):
# mean min(|N - N_gt|^2, |N + N_gt|^2), on the unit normal (PCPNet's is on its raw output).
# PCPNet's loss has no transform regulariser; L_reg is loss=deepfit's, since the backbone is.
defaults:
  - sin
  - _self_
form: unoriented
