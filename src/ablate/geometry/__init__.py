"""Pure, batched tensor geometry: PCA frames and normals, weighted n-jet fits, k-NN graphs inside patches."""
