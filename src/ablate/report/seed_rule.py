"""As many seeds as a table's claims need (``table.seeds: {min, max, until}``; table_spec.SeedRule).

One function decides, from a table's significance rows and the seeds each column has, which
columns get another seed and why each one stopped: the table sweep asks it after each round of
runs (hydra_plugins/ablate_table_sweeper), and the report states its answer beside the table, so
the two always agree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pandas as pd

from ablate.report.table_file import SeedRule, TableSpec

__all__ = ["Decision", "decide", "settled"]


@dataclass(frozen=True)
class Decision:
    """A column's next seed count (its present count where it stops) and why."""

    seeds: int
    target: int
    reason: str

    @property
    def more(self) -> bool:
        return self.target > self.seeds


def settled(rule: SeedRule, row) -> bool:
    """Whether a significance row meets the rule: the sign settled (the seed-level test significant
    and the interval clear of zero), or the interval's half-width at most the rule's."""
    low, high = float(row["ci_low"]), float(row["ci_high"])
    if math.isnan(low) or math.isnan(high):
        return False
    if rule.half_width is None:
        return row["significant"] == "yes" and (low > 0 or high < 0)
    return (high - low) / 2 <= rule.half_width


def decide(spec: TableSpec, significance: pd.DataFrame, seeds: dict[str, int], learned: dict[str, bool]
           ) -> dict[str, Decision]:
    """Per learned column: its seeds now, the seeds it should have next, and why.

    A column below the rule's minimum goes to the minimum. Each significance row that is not settled
    gives one more seed to its side with fewer seeds (to both when equal), if below the maximum. A
    column with no such row stops: every comparison it is in is settled, or at the maximum.
    """
    rule = spec.seed_rule
    assert rule is not None, f"table {spec.name} has a list of seeds, not a rule"
    columns = [label for label, flag in learned.items() if flag]
    wants: dict[str, list[str]] = {label: [] for label in columns}
    stuck: dict[str, list[str]] = {label: [] for label in columns}
    waiting: dict[str, list[str]] = {label: [] for label in columns}  # the other side gets the seed
    for row in significance.itertuples(index=False):
        row = row._asdict()
        pair = [label for label in (row["column"], row["baseline"]) if learned.get(label)]
        if not pair or settled(rule, row):
            continue
        what = f"{row['column']} vs {row['baseline']} not settled"
        open_ = [label for label in pair if seeds.get(label, 0) < rule.maximum]
        if not open_:
            for label in pair:
                stuck[label].append(what)
            continue
        fewest = min(seeds.get(label, 0) for label in open_)
        for label in pair:
            (wants if label in open_ and seeds.get(label, 0) == fewest else waiting)[label].append(what)
    decisions = {}
    for label in columns:
        have = seeds.get(label, 0)
        if have < rule.minimum:
            decisions[label] = Decision(have, rule.minimum, f"below the rule's minimum of {rule.minimum}")
        elif wants[label]:
            decisions[label] = Decision(have, have + 1, "; ".join(wants[label]))
        elif waiting[label]:
            decisions[label] = Decision(have, have, "the other side has fewer seeds: " + "; ".join(waiting[label]))
        elif stuck[label]:
            decisions[label] = Decision(have, have, f"stopped at the maximum of {rule.maximum}: " + "; ".join(stuck[label]))
        else:
            decisions[label] = Decision(have, have, f"stopped at {have} seeds: every comparison it is in is settled")
    return decisions
