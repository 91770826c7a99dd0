# Shared by the sweep scripts here (sourced): each step is an ordinary resumable sweep on the mesh
# benchmark, after which every complete mesh run is also evaluated on the procedural benchmark's
# test shapes (issue 20 item 6; no retraining), on the first 250 .pidx points as budget=cpu
# evaluates. Run a script again after a kill: complete runs and evaluations are skipped, a killed
# run resumes from its last epoch.
sweep() { python -m ablate -m data=meshes "$@"; on_procedural || echo "$0: a procedural evaluation failed (above); the sweep goes on"; }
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
