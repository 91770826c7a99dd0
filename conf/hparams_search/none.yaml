# @package _global_
# No search: -m runs a table's jobs (+table=NAME) or the basic sweep of the values given, and exits
# 1 if a run failed. The sweeper is chosen here, not in config.yaml, so that a search's option
# (hparams_search=topk_optuna) can choose its own: Hydra lets the primary config's choice win.
defaults:
  - override /hydra/sweeper: table
