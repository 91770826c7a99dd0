# @package _global_
# Optuna's search (pip install "ablate[optuna]") of the top-k experiment's learning rate and k for
# the lowest validation RMSE a run returns (degrees, over the benchmark's validation shapes: the
# test splits stay unseen); each trial is an ordinary run folder:
#   ablate -m hparams_search=topk_optuna [hydra.sweeper.n_trials=N budget=...]
# The best trial is printed and written to the sweep folder's optimization_results.yaml (runs/).
defaults:
  - /experiment: topk
  - override /hydra/sweeper: optuna

hydra:
  hydra_logging:
    loggers:
      alembic: {level: WARNING}   # optuna imports alembic, which would log each of its plugins
  sweeper:
    direction: minimize
    study_name: topk
    n_trials: 20
    n_jobs: 1
    sampler:
      _target_: optuna.samplers.TPESampler
      seed: 0
      n_startup_trials: 10   # random trials before TPE models the results
    params:
      optimizer.lr: tag(log, interval(1e-4, 1e-1))
      k: int(interval(16, 256))   # at most points_per_patch (256)
