#!/usr/bin/env bash
# Issue 21's runs: the three other learned families of Tables 1 and 8 at r = 256, budget=cpu, seeds 0 and 1.
set -euo pipefail
python -m ablate -m data=meshes +experiment=iterative,offset_update,regression seed=0,1
python -m ablate -m data=meshes +experiment=iterative,offset_update selection=topk k=50 seed=0,1
