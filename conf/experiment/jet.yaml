# @package _global_
# Classic Jet (CGAL's jet_estimate_normals): the PCA path with a uniform n-jet fit.
defaults:
  - pca
  - override /fit: jet
name: jet
jet_order: 2
run_name: n${neighbors}-o${jet_order}
