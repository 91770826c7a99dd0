# Iteratively re-weighted PCA plane (Lenssen et al., model/iterative.py); the estimator passes
# point_dim and global_dim. iterations: 1 is the weighted PCA plane of the estimator's weights.
_target_: ablate.model.iterative.IterativePCAFitter
_partial_: true
iterations: 3             # plane fits: the first with the weighting's weights, then re-weighted ones
width: ${backbone.width}
local_neighbors: 16       # each point's local PCA normal: it and its 16 nearest fitted points
offset: 0.01              # every re-predicted weight is offset + sigmoid(h), as DeepFit's
