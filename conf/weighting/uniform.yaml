# All weights 1 (classic fits).
_target_: ablate.model.weighting.UniformWeighting
_partial_: true
