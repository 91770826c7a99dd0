# ablate's default: DeepFit's loss as the paper's text gives it (model/losses.py),
# L = center L_center + alpha1 L_neighbors + alpha2 L_reg. loss=deepfit_release is the
# released code's loss; the comments give the release's value where it differs.
_target_: ablate.model.losses.DeepFitLoss
alpha1: 1.0
alpha2: 1.0
center: 1.0               # factor of mean |N_gt x N|              (release: 0.5)
consistency: 0.25         # weight of mean(w |T_j x N_j|)
log_weight: 0.05          # weight of -mean(log w)
neighbor_target: center   # T_j: the centre's normal, or each point's own (release: own)
transform_form: product   # A A^T - I, or the elementwise A * A^T - I (release: elementwise)
point_transform: 0.0      # QSTN rotation; zero in the product form    (release: 0.1)
feature_transform: 0.01   # 64x64 feature STN
offset: 0.0               # factor of the update's mean squared offset (AdaFit: 0.1); added later:
                          # enters a run's identity only when set
