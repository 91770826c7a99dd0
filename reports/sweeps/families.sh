#!/usr/bin/env bash
# Issue 21's runs: Table 8's DeepFit variants of the three other learned families (Table 1's columns until 2026-12-22) at r = 256, budget=cpu, seeds 0 and 1.
set -euo pipefail
python -m ablate -m data=meshes +experiment=iterative,offset_update,regression seed=0,1
python -m ablate -m data=meshes +experiment=iterative,offset_update selection=topk k=50 seed=0,1
