# Weighted PCA plane fit.
_target_: ablate.model.fit.PCAFitter
