# Weighted n-jet fit.
_target_: ablate.model.fit.JetFitter
order: ${jet_order}
