# The default run: DeepFit (the baseline) on the built-in procedural benchmark.
# Experiments (conf/experiment/) state only how they differ from this; budgets
# (conf/budget/) state only how they differ from the training schedule below, which is
# that of DeepFit's release (epochs, patches, batch, Adam, LR steps). Where ablate's
# baseline trains otherwise than the release (loss terms, weight decay, draws, fallback,
# STN init), the key's comment gives the release's value; +experiment=deepfit_release sets
# them all (README: "Differences from DeepFit's release").
defaults:
  - data: procedural
  - backbone: pointnet
  - weighting: deepfit
  - selection: none
  - update: none
  - fit: jet
  - loss: deepfit
  - logger: tensorboard     # csv, mlflow, wandb, none, or several: logger=[tensorboard,csv]
  - callbacks: default
  - _self_
  - budget: cpu       # after _self_: a budget changes the training values set below
  - hparams_search: none   # the sweeper of -m: none (a table's jobs, +table=NAME, or the basic sweep), topk_optuna
  - override hydra/help: ablate

name: baseline            # experiment name; set by each experiment file
points_per_patch: 256     # r: neighbours per patch (the paper uses 256 and 512)
k: ${points_per_patch}    # top-k: points kept for the fit (k = r is no selection)
jet_order: 3              # n-jet order, 1-4
neighbors: 18             # classic baselines: neighbours besides the query point (CGAL's k)
update_neighbors: 16      # m: neighbours inside the patch for the point update
seed: 0
learned: true             # a trained network (false: a classic fit, deterministic, not seeded)
train_scale: 1            # the budget's training times N: its epochs and LR milestones (Table 7)
force: false              # run again from scratch, removing this config's earlier results
threads: null             # torch threads per run (null: every CPU the run may use), whatever the launcher
compile: false            # torch.compile the backbone (bench/bench_model.py: whether it pays on your device)
checkpoint:
  every_n_train_steps: null  # also save checkpoints/last.ckpt every N steps (null: at epoch ends only)
figures:
  shapes: first       # error maps (and patch views) in figures/ and TensorBoard: first (the first test
                      # shape), all, [] (none) or a list of test shape names

datamodule:
  _target_: ablate.data.datamodule.PatchDataModule
  points_per_patch: ${points_per_patch}
  patches_per_shape: 1000
  batch_size: 512
  seed: ${seed}
  eval_points: null       # null: every .pidx point; N: the first N of each shape's .pidx
  val_patches_per_shape: 100
  draws: per_shape        # training centres: patches_per_shape from every cloud, or pooled: as many
                          # drawn at random from all clouds' points together (DeepFit's release)
  drop_last: true         # drop an epoch's last partial training batch (DeepFit's release keeps it: false);
                          # added after runs were recorded: enters a run's identity only when false
  ball: null              # null: patches of the r nearest neighbours; {radius: F, pca: true|false}: PCPNet's ball
                          # patches, at most r points within F x the cloud's bounding-box diagonal (data/ball.py);
                          # added after runs were recorded: enters a run's identity only when set
  num_workers: 0
  device: null            # where patches are made: null (the loaders, KD-trees on the CPU), auto (the
                          # training device: k-NN by distances there), or a device name (cpu, cuda:0)

optimizer:
  _target_: torch.optim.Adam
  _partial_: true
  lr: 1.0e-3
  weight_decay: 0.0       # DeepFit's release: 1.0e-7

scheduler:
  _target_: torch.optim.lr_scheduler.MultiStepLR
  _partial_: true
  milestones: ['${times:200,${train_scale}}', '${times:500,${train_scale}}']
  gamma: 0.1

trainer:
  _target_: lightning.Trainer
  max_epochs: ${times:600,${train_scale}}
  accelerator: auto
  devices: 1
  log_every_n_steps: 10
  check_val_every_n_epoch: 1
  deterministic: false

# One folder per identity (ablate/runs/identity.py): a readable part, set per experiment from the
# settings it reads, then the identity hash, so different configs never share a folder and a
# sweep that meets a finished run skips it.
run_name: r${points_per_patch}-o${jet_order}-s${seed}
hydra:
  run:
    dir: runs/${data.name}/${budget.name}/${name}/${run_name}-${run_id:}
  sweep:
    dir: runs
    subdir: ${data.name}/${budget.name}/${name}/${run_name}-${run_id:}
  output_subdir: null     # the runner writes .hydra/ once the folder is known to be this run's
  job:
    name: run             # the run's log: RUN_DIR/run.log
    chdir: false
  job_logging:
    handlers:
      file:
        delay: true       # run.log is opened at the first line, after the folder is judged this run's (a link is refused or, with force, removed)
  callbacks:
    writable:             # a read-only run or sweep folder: one line before Hydra writes there
      _target_: ablate.cli.writable.WritableOutput
