# MLflow (pip install "ablate[mlflow]"): every run logs to one store, runs/mlflow.db beside the run
# folders, so that `mlflow ui --backend-store-uri sqlite:///runs/mlflow.db` compares them all by
# their settings (params) and metrics; each MLflow run is tagged with its run folder (run_dir).
# SQLite, because MLflow refuses its file store (maintenance mode) and SQLite lets the runs of a
# parallel sweep log at once; force=true clears a run folder, not its earlier record here.
# logger.mlflow.tracking_uri=URL logs to a server instead.
mlflow:
  _target_: ablate.pipeline.tracking.MLFlowLogger
  experiment_name: ablate
  run_name: ${name}-${run_name}
  tracking_uri: sqlite:///runs/mlflow.db
