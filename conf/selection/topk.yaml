# Dynamic top-k selection: fit the k largest-weight points (k = r is no selection).
_target_: ablate.model.selection.TopKSelection
k: ${k}
