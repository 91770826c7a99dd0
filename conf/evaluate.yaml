# `ablate evaluate run=RUN_DIR data=pcpnet data.root=DIR` (also python -m ablate.evaluate): a
# trained run on another benchmark, without training, into a run folder of its own.
defaults:
  - data: pcpnet
  - override hydra/job_logging: stdout
  - override hydra/hydra_logging: disabled
  - _self_
run: ???           # a complete run folder: the trained model (or classic estimator) to evaluate
eval_points: null  # null: every .pidx point of a test shape; N: the first N
runs_dir: runs     # the evaluation's folder: RUNS_DIR/<data>/<source budget>/evaluate/<source folder>-<identity>
force: false       # evaluate again, removing this evaluation's earlier results
hydra:
  run:
    dir: .
  output_subdir: null
