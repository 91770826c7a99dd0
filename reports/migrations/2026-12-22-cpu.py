"""One-off migration of a report's results.csv, run once on 2026-12-22: the CPU each run was trained on.

Runs record their CPU (machine.cpu in summary.json) from commit bc0811b on, but a results.csv
had no column for it, so the committed records lost it. This project's runs were trained on two
kinds of 2-vCPU VM, and each run's finish time tells which: an Intel VM (a Sapphire Rapids class
CPU; its model name was never recorded) for every run finished from 2026-12-14 to 2026-12-16, and
an AMD EPYC VM for every run finished on 2026-12-18 (reports/notes.md, "Speed in detail", names
both; no committed run finished on 2026-12-17). This writes that CPU into the rows whose cpu is
empty, with the model name the AMD runs' summaries record; rows that have one keep it.

    python reports/migrations/2026-12-22-cpu.py reports/results.csv reports/reruns/results.csv ...
"""

import sys
from pathlib import Path


from ablate.runs.catalogue import read_table

INTEL, AMD = "Intel (Sapphire Rapids class)", "AMD EPYC"
LAST_INTEL_DAY, FIRST_AMD_DAY = "2026-12-16", "2026-12-18"


def cpu_of(finished: str) -> str:
    day = str(finished)[:10]
    if "2026-12-14" <= day <= LAST_INTEL_DAY:
        return INTEL
    if day >= FIRST_AMD_DAY:
        return AMD
    raise ValueError(f"a run finished on {day}: neither VM's days; this migration was written for the committed records")


def migrate(path: Path) -> int:
    """Fill the empty cpu cells of one results.csv; the number of runs filled."""
    frame = read_table(path)
    empty = frame["cpu"].isna() | (frame["cpu"] == "")
    frame.loc[empty, "cpu"] = frame.loc[empty, "finished"].map(cpu_of)
    frame.to_csv(path, index=False)
    return int(frame.loc[empty, "run_dir"].nunique())


if __name__ == "__main__":
    for name in sys.argv[1:]:
        print(f"{name}: cpu written for {migrate(Path(name))} runs")
