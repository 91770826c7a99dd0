# DeepFit's released loss (sitzikbs/DeepFit, train_n_est.py compute_loss), term for term:
# 0.5 mean|N_gt x N| + 0.25 mean(w |N_j,gt x N_j|) - 0.05 mean(log w)
# + 0.1 MSE(R * R^T, I) + 0.01 MSE(A * A^T, I), with * elementwise.
defaults:
  - deepfit
  - _self_
center: 0.5
neighbor_target: own
transform_form: elementwise
point_transform: 0.1
