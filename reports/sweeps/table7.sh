#!/usr/bin/env bash
# Table 7's runs (conf/table/table7.yaml) on the mesh benchmark, most informative first: the 4x
# runs, then the 1x reruns (their committed results, from folders with checkpoints), then 16x.
# Every step is an ordinary resumable sweep: run this again after a kill and complete runs are
# skipped, a killed one resumes from its last epoch. The last line is the table's own sweep,
# which then finds every run complete.
set -euo pipefail
sweep() { python -m ablate -m data=meshes "$@"; }
sweep +experiment=baseline,update,topk,full train_scale=4 seed=0,1
sweep +experiment=baseline,update points_per_patch=512 train_scale=4 seed=0,1
sweep +experiment=baseline,update,topk,full train_scale=1 seed=0,1
sweep +experiment=baseline,update points_per_patch=512 train_scale=1 seed=0,1
sweep +experiment=baseline,update,topk,full train_scale=16 seed=0,1
python -m ablate -m data=meshes +table=table7
