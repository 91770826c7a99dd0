data:
  name: meshes
  kind: meshes
  mesh_dir: ../shared/data/meshes
  root: .cache/benchmarks/meshes
  n_points: 100000
  n_eval: 5000
  seed: 3627473
  progress: true
  train:
  - fandisk
  - couplingdown
  - anchor
  - bunny
  - armadillo
  - dragon
  - elephant
  - cow
  test:
  - icosahedron
  - octahedron
  - star
  - cube
  - pipe
  - rotor
  - pinion
  - part
  - joint
  - helmet
  - knot
  - homer
  - camel
  - bull
  - horse
  - spot
  - teapot
  - rocker-arm
  - nefertiti
  analytic:
  - sphere_analytic
  - cylinder_analytic
  - sheet_analytic
  validation:
  - star
  - bull
backbone:
  _target_: ablate.model.backbone.PointNetBackbone
  width: 0.25
  point_transform: true
  feature_transform: true
weighting:
  _target_: ablate.model.weighting.DeepFitWeighting
  _partial_: true
  width: 0.25
  offset: 0.01
selection:
  _target_: ablate.model.selection.TopKSelection
  k: 50
update:
  _target_: ablate.model.update.PointwiseUpdate
  _partial_: true
  m: 16
fit:
  _target_: ablate.model.fit.JetFitter
  order: 3
loss:
  _target_: ablate.model.losses.DeepFitLoss
  alpha1: 1.0
  alpha2: 1.0
  consistency: 0.25
  log_weight: 0.05
  point_transform: 0.1
  feature_transform: 0.01
name: full
points_per_patch: 256
k: 50
jet_order: 3
neighbors: 18
update_neighbors: 16
seed: 2
learned: true
force: false
checkpoint:
  every_n_train_steps: null
datamodule:
  _target_: ablate.data.datamodule.PatchDataModule
  points_per_patch: 256
  patches_per_shape: 64
  batch_size: 64
  seed: 2
  eval_points: 250
  val_patches_per_shape: 16
  num_workers: 0
optimizer:
  _target_: torch.optim.Adam
  _partial_: true
  lr: 0.001
scheduler:
  _target_: torch.optim.lr_scheduler.MultiStepLR
  _partial_: true
  milestones:
  - 8
  - 11
  gamma: 0.1
trainer:
  _target_: lightning.Trainer
  max_epochs: 12
  accelerator: auto
  devices: 1
  log_every_n_steps: 10
  check_val_every_n_epoch: 1
  deterministic: false
run_name: r256-k50-o3-s2
budget:
  name: cpu
  description: backbone width 0.25; 12 epochs of 64 patches per shape, batch 64, LR
    steps at 8 / 11; first 250 .pidx points per test shape
