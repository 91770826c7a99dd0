# @package _global_
# DeepFit + dynamic top-k selection (Sec. IV-C); the paper's k is 50 for r = 256, 100 for r = 512.
defaults:
  - override /selection: topk
name: topk
k: ${paper_k:${points_per_patch}}   # the paper's k: 50 at r = 256, 100 at r = 512 (ablate.runs.resolvers.paper_k)
run_name: r${points_per_patch}-k${k}-o${jet_order}-s${seed}
