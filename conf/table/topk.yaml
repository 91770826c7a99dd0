# @package _global_
# Table 2: top-k values; k = r is the baseline (no selection).
seeds: [0]
hydra:
  sweeper:
    params:
      +arm: topk-r256-k30,topk-r256-k50,topk-r256-k100,topk-r256-k150,baseline-r256,topk-r512-k50,topk-r512-k100,topk-r512-k150,baseline-r512
      seed: ${csv:${seeds}}
