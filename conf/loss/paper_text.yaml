# The loss as the paper's text writes it (Zhou et al. Sec. IV-F; model/losses.py):
# L = L_center + alpha1 L_neighbors + alpha2 L_reg, with
# L_neighbors = (1/k)[-sum log w + sum w |N_gt x N_j|]   (factors 1 and 1; loss=deepfit: 0.05, 0.25)
# L_reg = |I - A A^T|, read as the Frobenius norm, not squared: bars on a matrix are the usual
# notation of its norm, and the regulariser the text cites, PointNet's, is the (squared) Frobenius
# norm ||I - A A^T||_F^2 of the same matrix; without a square the text's bars are the norm itself.
# Which transformer: the text says "PointNet's transformation matrix regularization terms" without
# naming one of its two (the QSTN and the 64x64 feature transform); in PointNet, A is the feature
# transform. The QSTN's rotation R has R R^T = I exactly, so its term is zero and both readings are
# the same loss; it gets weight 0 (the unsquared norm's gradient on R's rounding error is noise of
# unit size, not zero).
# alpha1 and alpha2 are "chosen empirically"; the paper gives no values: 1 writes the formula as printed.
defaults:
  - deepfit
  - _self_
alpha1: 1.0
alpha2: 1.0
center: 1.0
consistency: 1.0          # weight of mean(w |N_gt x N_j|)
log_weight: 1.0           # weight of -mean(log w)
neighbor_target: center   # N_gt: the centre point's ground-truth normal
transform_form: frobenius # mean over the batch of ||A A^T - I||_F
point_transform: 0.0      # QSTN rotation: zero for a rotation
feature_transform: 1.0    # 64x64 feature STN: A
