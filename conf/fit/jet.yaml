# Weighted n-jet fit.
_target_: ablate.model.fit.JetFitter
order: ${jet_order}
fallback_count: 18      # fit with uniform weights unless at least this many weights exceed
fallback_weight: 1.0e-3 # this value (DeepFit's release: more than 18, i.e. fallback_count 19)
