"""As many seeds as a claim needs: the seed rule's decisions, its table file, and a sweep made by it."""

from __future__ import annotations

import re

import pandas as pd
import pytest

from ablate import runs
from ablate.core.config import ConfigError
from ablate.report.seed_rule import decide
from ablate.report.table_file import SeedRule, parse_table
from support import command

COLUMNS = [{"label": "A", "overrides": []}, {"label": "B", "overrides": [], "baseline": "A"},
           {"label": "C", "overrides": [], "baseline": "A"}]


def _spec(seeds):
    return parse_table("t", {"title": "t", "seeds": seeds, "columns": COLUMNS}, "table/t.yaml")


def _rows(*rows):
    return pd.DataFrame([{"column": c, "baseline": b, "ci_low": lo, "ci_high": hi, "significant": sig}
                         for c, b, lo, hi, sig in rows])


LEARNED = {"A": True, "B": True, "C": True}


def test_the_rule_parses_and_lists_the_seeds_a_column_may_get():
    spec = _spec({"min": 3, "max": 5})
    assert spec.seed_rule == SeedRule(3, 5) and spec.seeds == (0, 1, 2, 3, 4) and spec.expected_seeds == 3
    assert _spec({"min": 2, "max": 4, "until": {"half_width": 0.1}}).seed_rule == SeedRule(2, 4, 0.1)
    assert _spec([0, 1]).seed_rule is None and _spec([0, 1]).expected_seeds == 2


@pytest.mark.parametrize("seeds, message", [
    ({"min": 1, "max": 3}, "table.seeds.min = 1: expected an integer >= 2"),
    ({"min": 3, "max": 2}, "max = 2 is below min = 3"),
    ({"min": 2, "max": 3, "until": "forever"}, "expected sign or {half_width: DEGREES}"),
    ({"min": 2, "max": 3, "util": "sign"}, "unknown key(s) ['util']"),
])
def test_a_bad_rule_is_one_line_naming_the_key(seeds, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        _spec(seeds)


def test_an_unsettled_comparison_gets_a_seed_on_its_side_with_fewer():
    spec = _spec({"min": 2, "max": 4})
    significance = _rows(("B", "A", 0.2, 0.8, "yes"), ("C", "A", -0.1, 0.5, "no"))
    first = decide(spec, significance, {"A": 2, "B": 2, "C": 2}, LEARNED)
    assert first["B"].target == 2 and "settled" in first["B"].reason
    assert first["A"].target == 3 and first["C"].target == 3  # equal seeds: both sides
    later = decide(spec, significance, {"A": 2, "B": 2, "C": 3}, LEARNED)
    assert later["A"].target == 3 and later["C"].target == 3 and "other side has fewer" in later["C"].reason
    done = decide(spec, significance, {"A": 4, "B": 2, "C": 4}, LEARNED)
    assert not any(d.more for d in done.values()) and "maximum of 4" in done["C"].reason


def test_significant_but_an_interval_through_zero_is_not_settled_and_half_width_rules_differ():
    through_zero = _rows(("B", "A", -0.05, 0.6, "yes"), ("C", "A", 0.1, 0.3, "yes"))
    sign = decide(_spec({"min": 2, "max": 4}), through_zero, {"A": 3, "B": 3, "C": 3}, LEARNED)
    assert sign["B"].more and not sign["C"].more
    width = decide(_spec({"min": 2, "max": 4, "until": {"half_width": 0.2}}), through_zero,
                   {"A": 3, "B": 3, "C": 3}, LEARNED)
    assert width["B"].more and not width["C"].more  # half-widths 0.325 and 0.1
    below = decide(_spec({"min": 3, "max": 4}), through_zero, {"A": 2, "B": 3, "C": 3}, LEARNED)
    assert below["A"].target == 3 and "minimum" in below["A"].reason


@pytest.mark.slow
def test_a_sweep_by_rule_adds_seeds_only_where_needed_and_resumes(small_data, tmp_path):
    """A half-width no two smoke runs reach: every column is trained to the maximum, one round at a
    time, the report says why each stopped, and the same command again trains nothing."""
    (tmp_path / "conf" / "table").mkdir(parents=True)
    (tmp_path / "conf" / "table" / "rule.yaml").write_text(
        "# @package _global_\ntable:\n  title: rule\n  seeds: {min: 2, max: 3, until: {half_width: 0.000001}}\n"
        "  columns:\n    - {label: base, overrides: [+experiment=baseline]}\n"
        "    - {label: full, overrides: [+experiment=full], baseline: base}\n"
        "    - {label: pca, overrides: [+experiment=pca, neighbors=18], baseline: base}\n")
    sweep = tmp_path / "runs"
    args = ["-m", "+table=rule", f"hydra.searchpath=[file://{tmp_path / 'conf'}]", "budget=smoke", *small_data,
               f"hydra.sweep.dir={sweep}"]
    result = command("ablate", *args)
    assert result.returncode == 0, result.stderr
    summaries = [runs.read_summary(p.parent) for p in sweep.rglob(runs.SUMMARY)]
    assert sorted((s.experiment, s.seed) for s in summaries if s.experiment != "pca") == [
        ("baseline", 0), ("baseline", 1), ("baseline", 2), ("full", 0), ("full", 1), ("full", 2)]
    log = result.stdout + result.stderr
    assert "table rule, round 1: full: 2 seeds; another seed" in log and "round 2: full: 3 seeds; stopped at the maximum of 3" in log

    out = tmp_path / "reports"
    report = command("ablate report", "--runs", str(sweep), "--out", str(out), "--config-dir", str(tmp_path / "conf"),
                     "--table", "rule")
    assert report.returncode == 0, report.stderr
    md = (out / "rule.md").read_text()
    assert "Seed rule: 2 to 3 seeds a column, until each gain's 95% interval is at most ±1e-06°" in md
    assert "- full: 3 seeds; stopped at the maximum of 3: full vs base not settled" in md

    again = command("ablate", *args)
    assert again.returncode == 0
    assert (again.stdout + again.stderr).count("is complete") == 7  # 3 + 3 learned runs and the classic one: none trained

    # Elsewhere, with the report's results.csv as the known records: the same decisions, nothing trained.
    elsewhere = tmp_path / "elsewhere"
    known = command("ablate", *args[:-1], f"hydra.sweep.dir={elsewhere}", f"hydra.sweeper.known_results={out / 'results.csv'}")
    assert known.returncode == 0, known.stderr
    assert "round 2: full: 3 seeds; stopped at the maximum of 3" in known.stdout + known.stderr
    assert not list(elsewhere.rglob(runs.SUMMARY))
