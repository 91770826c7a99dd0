# PCPNet's loss as its release trains (paulguerrero/pcpnet, train_pcpnet.py, compute_loss with the
# defaults normal_loss=ms_euclidean, outputs=[unoriented_normals]): mean min(|o - N_gt|^2, |o + N_gt|^2)
# on the network's raw output o turned back by the QSTN rotation, and no transform regulariser.
defaults:
  - pcpnet
  - _self_
raw: true                 # on the regression's output before normalisation (loss=pcpnet: the unit normal)
feature_transform: 0.0    # the release's loss has no L_reg
