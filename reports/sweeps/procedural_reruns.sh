#!/usr/bin/env bash
# Retrain, on this machine, the runs whose folders are gone (Table 3's 24 runs and Table 7's x4
# runs other than the r = 512 +update, all trained on another CPU) and evaluate each on the
# procedural benchmark's test shapes: issue 20 item 6 needs a checkpoint per run. A rerun on
# another kind of CPU is another draw of the same run (reports/notes.md, "Table 3 rerun on another
# CPU"), so these runs are never joined to reports/results.csv, where their settings already have
# the committed records: run this from a folder of its own (its runs/ is made there), not from the
# folder table7.sh runs in, and report them with their own --runs (reports/procedural/,
# reports/reruns/). Resumable as table7.sh is.
set -euo pipefail
source "$(dirname "$0")/lib.sh"
sweep +table=table3
sweep +experiment=baseline,update,topk,full train_scale=4 seed=0,1
sweep +experiment=baseline points_per_patch=512 train_scale=4 seed=0,1
