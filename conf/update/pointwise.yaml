# Point-wise position update from m in-patch neighbours; the estimator passes feature_dim.
_target_: ablate.model.update.PointwiseUpdate
_partial_: true
m: ${update_neighbors}
