#!/usr/bin/env bash
# The extra seeds of the seed-level tests (reports/notes.md, "Significance"): Tables 1, 3 (both r) and
# 8 and Table 7 at x1 and x4 to 5 seeds per column, Table 7 at x16 to 3, on the mesh benchmark at
# budget=cpu. Ordered so that a session that is cut off has finished the cheapest, most-cited runs
# first: Table 3 (whose r = 256 columns are also Table 1's, Table 7's x1 and Table 8's anchors), Table
# 8's DeepFit variants of the other families, Table 7's x4, then its x16 (about 100 minutes a run on 2 busy cores).
# Run from a clean git worktree so that every run records its commit, at low priority
# (nice -n 19); a killed sweep resumes (complete runs are skipped, a killed one goes on from its
# last epoch). The seeds already in reports/results.csv are not named here: their folders are gone,
# and a rerun on another CPU would be another draw under the same identity.
set -euo pipefail
sweep() { python -m ablate -m data=meshes "$@"; }
sweep +table=table3 'table.seeds=[3,4]'
sweep +experiment=iterative,offset_update,regression seed=2,3,4
sweep +experiment=iterative,offset_update selection=topk k=50 seed=2,3,4
sweep +experiment=baseline jet_order=1 seed=2,3,4   # Table 8's DeepFit, jet order 1 (seeds 0, 1: Table 4's runs)
sweep +experiment=baseline,update train_scale=4 seed=2,3,4
sweep +experiment=topk,full k=50 train_scale=4 seed=2,3,4
sweep +experiment=baseline,update points_per_patch=512 train_scale=4 seed=2,3,4
sweep +experiment=baseline,update train_scale=16 seed=2
sweep +experiment=topk,full k=50 train_scale=16 seed=2
