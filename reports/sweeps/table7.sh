#!/usr/bin/env bash
# Table 7's runs (conf/table/table7.yaml) on the mesh benchmark, ordered so that a session that is
# cut off (its run folders are lost with it) has finished the most informative runs it could: one
# x16 run takes about 100 minutes beside other work on 2 cores, an r = 512 x4 run about 30. So the
# x16 baseline of seed 0, the r = 512 +update x4 cells, the x16 +update of seed 0, then the rest of
# x16, then the x1 and x4 runs again (their results are committed in reports/results.csv, but
# their folders, which the evaluations below need, are gone). After each step every complete mesh
# run is also evaluated on the procedural benchmark's test shapes (issue 20 item 6; no
# retraining), on the first 250 .pidx points as budget=cpu evaluates. Every step is an ordinary
# resumable sweep: run this again after a kill and complete runs and evaluations are skipped, a
# killed run resumes from its last epoch. The last line is the table's own sweep, which then finds
# every run complete.
set -euo pipefail
sweep() { python -m ablate -m data=meshes "$@"; on_procedural || echo "table7.sh: a procedural evaluation failed (above); the sweep goes on"; }
on_procedural() {
  python - <<'PY'
import subprocess, sys
from ablate.runs.query import runs_frame
frame = runs_frame("runs/meshes")
for run in frame[frame.status == "complete"].run:
    if "/evaluate/" not in run:
        subprocess.run([sys.executable, "-m", "ablate", "evaluate", f"run=runs/meshes/{run}", "data=procedural", "eval_points=250"], check=True)
PY
}
sweep +experiment=baseline train_scale=16 seed=0
sweep +experiment=update points_per_patch=512 train_scale=4 seed=0,1
sweep +experiment=update train_scale=16 seed=0
sweep +experiment=baseline,update train_scale=16 seed=1
sweep +experiment=topk,full train_scale=16 seed=0,1
sweep +experiment=baseline,update,topk,full train_scale=1 seed=0,1
sweep +experiment=baseline,update points_per_patch=512 train_scale=1 seed=0,1
sweep +experiment=baseline,update,topk,full train_scale=4 seed=0,1
sweep +experiment=baseline points_per_patch=512 train_scale=4 seed=0,1
python -m ablate -m data=meshes +table=table7
