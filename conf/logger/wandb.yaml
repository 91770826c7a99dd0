# Weights & Biases (pip install "ablate[wandb]"); offline unless logger.wandb.offline=false.
wandb:
  _target_: lightning.pytorch.loggers.WandbLogger
  project: ablate
  name: ${name}-${run_name}
  offline: true
