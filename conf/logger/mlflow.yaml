# MLflow (pip install "ablate[mlflow]"): a local store in the run folder's mlruns/ unless
# logger.mlflow.tracking_uri names a server.
mlflow:
  _target_: lightning.pytorch.loggers.MLFlowLogger
  experiment_name: ablate
  run_name: ${name}-${run_name}
  tracking_uri: null
