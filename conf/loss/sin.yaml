# The sin loss on the centre normal alone, mean |N_gt x N| (model/losses.py NormalLoss), for
# estimators with no per-point normals or weights to train (fit=regression, fit=iterative);
# L_reg as loss=deepfit's.
_target_: ablate.model.losses.NormalLoss
form: sin                 # sin: |N_gt x N|; unoriented: min |N -+ N_gt|^2 (PCPNet's, loss=pcpnet);
                          # distance: min |N -+ N_gt| (Lenssen et al.'s, loss=lenssen)
center: 1.0               # factor of the final normal's term
iterations: 0.0           # factor of the sum over an iterative fit's earlier iterations (1: all weigh the same)
transform_form: product   # A A^T - I
point_transform: 0.0      # QSTN rotation; zero in the product form
feature_transform: 0.01   # 64x64 feature STN
