# No point update.
_target_: ablate.model.update.NoUpdate
_partial_: true
