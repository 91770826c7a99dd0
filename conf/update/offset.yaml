# Direct learned offsets (AdaFit's idea, model/offset.py): p_j + MLP(f_j), starting as the
# identity; the estimator passes feature_dim.
_target_: ablate.model.offset.OffsetUpdate
_partial_: true
width: ${backbone.width}
