# @package _global_
# The paper's method: point update, then top-k selection, then the jet fit.
defaults:
  - override /selection: topk
  - override /update: pointwise
name: full
k: ${paper_k:${points_per_patch}}   # the paper's k: 50 at r = 256, 100 at r = 512 (ablate.runs.resolvers.paper_k)
run_name: r${points_per_patch}-k${k}-o${jet_order}-s${seed}
