# @package _global_
# DeepFit + learned offsets applied directly (AdaFit's idea), in place of the paper's
# neighbour-difference update (+experiment=update).
defaults:
  - override /update: offset
name: offset_update
run_name: r${points_per_patch}-k${k}-o${jet_order}-s${seed}
