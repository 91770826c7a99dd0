# No fit: the normal regressed from the backbone's global feature (PCPNet's head, model/regression.py);
# the estimator passes point_dim and global_dim.
_target_: ablate.model.regression.RegressionFit
_partial_: true
width: ${backbone.width}
dropout: 0.3              # PCPNet's, after each hidden layer
