# @package _global_
# DeepFit's published training schedule, as in conf/config.yaml: 600 epochs, 1000 patches
# per shape per epoch, batch 512 (the release's run script; its published model says 1024),
# Adam 1e-3, MultiStep at 200 / 500, jet order 3, full-width backbone, every .pidx point
# evaluated. Needs a GPU (days on a CPU).
budget:
  name: paper
  description: DeepFit's published training (GPU)
