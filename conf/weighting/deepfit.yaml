# DeepFit weight head; the estimator passes the backbone dims.
_target_: ablate.model.weighting.DeepFitWeighting
_partial_: true
width: ${backbone.width}
offset: 0.01 # DeepFit: w = 0.01 + sigmoid(h)
init: split     # the split head's start: split (each part as its own layer) or joint (as DeepFit's one 1088-input layer)
