# @package _global_
# Table 1: ours (update + top-k) at r = 256 / 512 against PCA and Jet at 18 / 112 / 450 neighbours.
seeds: [0]
hydra:
  sweeper:
    params:
      +arm: full-r256-k50,full-r512-k100,pca-n18,pca-n112,pca-n450,jet-n18,jet-n112,jet-n450
      seed: ${csv:${seeds}}
