# @package _global_
# DeepFit: learned weights, all r points fitted (the default config).
name: baseline
