# Weights & Biases (pip install "ablate[wandb]"): offline unless logger.wandb.offline=false, into
# the run folder's wandb/ (`wandb sync RUN_DIR/wandb/offline-run-*` uploads it later).
wandb:
  _target_: ablate.pipeline.tracking.WandbLogger
  project: ablate
  name: ${name}-${run_name}
  offline: true
