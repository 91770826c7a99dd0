# Fit every patch point.
_target_: ablate.model.selection.NoSelection
