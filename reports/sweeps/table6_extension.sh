#!/usr/bin/env bash
# Issue 20 item 4's runs: Table 6's four columns of the paper's text (+experiment=paper_text) and
# of the release started as DeepFit starts its weight head (+experiment=deepfit_release_init), each
# alone and under the full method (update + top-k, k = 50), r = 256, budget=cpu, seeds 0 and 1, on
# the mesh benchmark. Run from a clean git worktree so that every run records its commit; a killed
# sweep resumes (complete runs are skipped, a killed one goes on from its last epoch).
set -euo pipefail
python -m ablate -m data=meshes +experiment=paper_text,deepfit_release_init seed=0,1
python -m ablate -m data=meshes +experiment=paper_text,deepfit_release_init selection=topk update=pointwise k=50 seed=0,1
