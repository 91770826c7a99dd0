# Lenssen et al.'s release (model/lenssen.py): its graph network re-weights each patch point's
# neighbourhood of its k nearest patch points, from an unweighted PCA plane; the fit returns the
# query's normal. Values are the release's (nnaisense/deep-iterative-surface-normal-estimation).
_target_: ablate.model.lenssen.LenssenFit
_partial_: true          # built by the estimator, so a bad value is its own one-line error
k_train: 48              # neighbours of each point in training (its train script's --k_train)
k_test: 64               # at evaluation (its eval script's --k_test; network_k64.pt)
fits_train: 8            # re-weighted fits after the PCA start, in training (train script's --iterations)
fits_test: 4             # at evaluation (eval script's --iterations)
dropout: 0.25            # on the softmax weights, in training
scale_neighbors: 16      # offsets scaled by offset_scale / the RMS length of the 16-NN edges
offset_scale: 0.2
