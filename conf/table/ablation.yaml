# @package _global_
# Table 3: baseline, + update, + top-k, + update + top-k, at r = 256 and 512.
seeds: [0]
hydra:
  sweeper:
    params:
      +arm: baseline-r256,update-r256,topk-r256-k50,full-r256-k50,baseline-r512,update-r512,topk-r512-k100,full-r512-k100
      seed: ${csv:${seeds}}
