# `ablate evaluate run=RUN_DIR data=pcpnet data.root=DIR` (also python -m ablate.pipeline.evaluate): a
# trained run on another benchmark, without training, into a run folder of its own; or
# `ablate evaluate normals_dir=... label=NAME budget_name=cpu data=...`: another method's results.
defaults:
  - data: pcpnet
  - override hydra/job_logging: stdout
  - override hydra/hydra_logging: disabled
  - override hydra/help: evaluate     # ablate evaluate --help (conf/hydra/help/evaluate.yaml)
  - _self_
run: null          # a complete run folder: the trained model (or classic estimator) to evaluate
trust: []         # with run=: modules besides ablate's whose classes its config may build (e.g. [my_heads])
normals_dir: null  # or another method's results: NAME.normals per test shape (PCPNet's layout)
label: null        # with normals_dir: its name, what a table column's `external:` selects
budget_name: null  # with normals_dir: the budget whose tables it joins (e.g. cpu)
eval_points: null  # null: every .pidx point of a test shape; N: the first N
precision: 32      # a run's networks: 32 (float32) or bf16 (bfloat16 autocast; enters the identity when bf16)
runs_dir: runs     # the evaluation's folder: RUNS_DIR/<data>/<source budget>/evaluate/<source folder>-<identity>
                   # (external results: RUNS_DIR/<data>/<budget>/external/<label>-<identity>)
force: false       # evaluate again, removing this evaluation's earlier results
hydra:
  run:
    dir: .
  output_subdir: null
