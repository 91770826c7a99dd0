#!/usr/bin/env bash
# Table 7's runs (conf/table/table7.yaml) that this sweep's folder holds, on the mesh benchmark:
# the x16 runs and the r = 512 +update x4 runs, ordered so that a session that is cut off has
# finished the most informative runs it could (one x16 run takes about 100 minutes beside other
# work on 2 cores, an r = 512 x4 run about 30). The x1 columns are Table 3's runs and the other x4
# runs were trained earlier (on another CPU; their records are in reports/results.csv, their
# folders are gone); procedural_reruns.sh retrains those in a folder of their own for the
# procedural evaluations, so that no rerun is joined to results.csv beside its committed record.
set -euo pipefail
source "$(dirname "$0")/lib.sh"
sweep +experiment=baseline train_scale=16 seed=0
sweep +experiment=update points_per_patch=512 train_scale=4 seed=0,1
sweep +experiment=update train_scale=16 seed=0
sweep +experiment=baseline,update train_scale=16 seed=1
sweep +experiment=topk,full train_scale=16 seed=0,1
