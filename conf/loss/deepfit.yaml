# L = L_center + alpha1 L_neighbors + alpha2 L_reg, with DeepFit's constants.
_target_: ablate.model.losses.DeepFitLoss
alpha1: 1.0
alpha2: 1.0
consistency: 0.25       # weight of mean(w |N_gt x N_j|)
log_weight: 0.05        # weight of -mean(log w)
point_transform: 0.1    # orthogonality of a non-quaternion point STN
feature_transform: 0.01 # orthogonality of the feature STN
