# @package _global_
# The paper's method: point update, then top-k selection, then the jet fit.
defaults:
  - override /selection: topk
  - override /update: pointwise
name: full
k: 50
run_name: r${points_per_patch}-k${k}-o${jet_order}-s${seed}
