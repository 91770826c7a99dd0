#!/usr/bin/env bash
# The main job on the built-in default (reports/default/, README "What it shows there"): DeepFit and
# the paper's method (update + top-k, k = 50) at r = 256, trained and tested on the procedural
# benchmark at budget=cpu, five seeds each, seed-major so that a session cut off has pairs. Run from a
# clean git worktree at low priority (each run records its commit); a killed sweep resumes. Then:
#   ablate report --runs RUNS --data procedural --budget cpu --table table3 \
#     --claims reports/default/claims.yaml --note ... --out reports/default
set -euo pipefail
python -m ablate -m seed=0,1,2,3,4 +experiment=baseline,full
