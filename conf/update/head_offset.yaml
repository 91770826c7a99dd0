# AdaFit's offsets as released (model/offset.py HeadOffsetUpdate): p_j + Linear(h_j), h_j the weight
# head's last hidden layer, the query point held fixed; the estimator passes the head's width.
# Needs weighting=deepfit (the head it branches from).
_target_: ablate.model.offset.HeadOffsetUpdate
_partial_: true
