"""Claims as data: what the README and the notes say, checked against the tables they rest on.

A report folder may hold a hand-written ``claims.yaml``; ``ablate report`` then writes
``claims.md`` and ``claims.csv`` beside the tables. Each claim names a table, a column expected
better (or worse) than another on a metric and a row (a split or the Average), optionally against
another such pair (a gain larger than another gain):

.. code-block:: yaml

    claims:
      - id: t3-full-256                       # the anchor in claims.md
        says: the paper's method beats DeepFit at r = 256
        table: table3
        column: 256 +update+top-k
        against: 256 baseline
        expect: better                        # or worse; metric: rmse (default) | pgp5_percent | pgp10_percent
      - id: t7-update-grows
        says: the update's gain grows from x1 to x4
        table: table7
        column: 256 +update x4
        against: 256 baseline x4
        than: [256 +update x1, 256 baseline x1]   # its gain against the other pair's

Each claim gets the gain with its 95% interval and the seed-level p (ablate.core.statistics) on
its own metric, and a verdict: **supported** (the expected direction, the seed-level test
significant and the interval clear of zero), **direction only** (the expected direction, not
both), **not supported** (the other direction, not both) or **contradicted** (the other
direction, both). The other metrics' verdicts are given where they differ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import yaml

from ablate.core.config import ConfigError
from ablate.core.metrics import METRIC_NAMES
from ablate.core.statistics import ALPHA, Comparison

from .tables import AVERAGE, METRIC_TITLES, TableResult, contrast_of, pooled_std

CLAIMS_YAML, CLAIMS_MD, CLAIMS_CSV = "claims.yaml", "claims.md", "claims.csv"
VERDICTS = ("supported", "direction only", "not supported", "contradicted")
UNITS = {"rmse": "°", "pgp5_percent": " pp", "pgp10_percent": " pp"}
CLAIM_COLUMNS = ["id", "says", "table", "compared", "metric", "gain", "ci_low", "ci_high", "p_seed", "seeds",
                 "detectable", "verdict", "quote", "other_metrics"]
_KEYS = {"id", "says", "table", "column", "against", "than", "expect", "metric", "row"}


@dataclass(frozen=True)
class Claim:
    """One claim of a claims.yaml (see the module's docstring)."""

    id: str
    says: str
    table: str
    column: str
    against: str
    expect: str = "better"
    metric: str = "rmse"
    row: str = AVERAGE
    than: tuple[str, str] | None = None  # (column, against) whose gain the claim's gain is compared with

    def coefficients(self) -> dict[str, float]:
        """The contrast whose positive sign means the claim holds: "column is better (worse) than
        against", minus the other pair's gain with ``than``. Each pair baseline first, as a table's
        significance row orders it, so that both draw the same bootstrap."""
        sign = 1.0 if self.expect == "better" else -1.0
        weights = {self.against: sign, self.column: -sign}
        if self.than is not None:
            for label, weight in zip(reversed(self.than), (-sign, sign)):
                weights[label] = weights.get(label, 0.0) + weight
        return weights

    def seeds(self, counts: tuple[int, ...]) -> str:
        """'3 v 3': the seeds of column, against (then the other pair's column, against)."""
        order = (1, 0, 3, 2)[:len(counts)] if len(counts) in (2, 4) else range(len(counts))
        return " v ".join(str(counts[i]) for i in order)

    def compared(self) -> str:
        pair = f"{self.column} vs {self.against}"
        return f"({pair}) vs ({self.than[0]} vs {self.than[1]})" if self.than else pair


def read_claims(path: Path) -> list[Claim]:
    """The claims of a claims.yaml; a malformed file is a ConfigError naming it, the claim and the key."""
    try:
        raw = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as err:
        raise ConfigError(f"{path}: not a readable claims file ({str(err).splitlines()[0]})") from None
    entries = raw.get("claims") if isinstance(raw, dict) else None
    if not isinstance(entries, list):
        raise ConfigError(f"{path}: expected a mapping with a `claims:` list")
    claims, seen = [], set()
    for number, entry in enumerate(entries, 1):
        at = f"{path}: claim {number}"
        if not isinstance(entry, dict):
            raise ConfigError(f"{at}: expected a mapping with id, says, table, column, against")
        at = f"{path}: claim {entry.get('id', number)!r}"
        unknown = sorted(set(entry) - _KEYS)
        if unknown:
            raise ConfigError(f"{at}: unknown key {unknown[0]!r}; the keys are {', '.join(sorted(_KEYS))}")
        for key in ("id", "says", "table", "column", "against"):
            if not isinstance(entry.get(key), str) or not entry[key].strip():
                raise ConfigError(f"{at}: {key} = {entry.get(key)!r}: expected a non-empty text")
        if entry["id"] in seen:
            raise ConfigError(f"{at}: the id appears twice; give each claim its own")
        seen.add(entry["id"])
        expect, metric = entry.get("expect", "better"), entry.get("metric", "rmse")
        if expect not in ("better", "worse"):
            raise ConfigError(f"{at}: expect = {expect!r}: expected better or worse")
        if metric not in METRIC_TITLES:
            raise ConfigError(f"{at}: metric = {metric!r}: expected one of {', '.join(METRIC_TITLES)}")
        than = entry.get("than")
        if than is not None and not (isinstance(than, list) and len(than) == 2 and all(isinstance(t, str) for t in than)):
            raise ConfigError(f"{at}: than = {than!r}: expected [column, against], two column labels")
        claims.append(Claim(entry["id"], entry["says"], entry["table"], entry["column"], entry["against"], expect,
                            metric, str(entry.get("row", AVERAGE)), tuple(than) if than else None))
    return claims


def verdict(result: Comparison) -> str:
    """One of VERDICTS for a comparison whose positive gain is what the claim says."""
    shown = result.significant == "yes" and (result.low > 0 or result.high < 0)
    if math.isnan(result.gain) or result.gain == 0:
        return "not supported"
    return ("supported" if shown else "direction only") if result.gain > 0 else (
        "contradicted" if shown else "not supported")


def _row_splits(result: TableResult, claim: Claim, where: str) -> tuple[str, ...]:
    if claim.row == AVERAGE:
        return result.spec.rows
    if claim.row not in result.spec.rows:
        raise ConfigError(f"{where}: row = {claim.row!r}: expected {AVERAGE} or a split of {claim.table} "
                          f"({', '.join(result.spec.rows)})")
    return (claim.row,)


def quote(gain: float, low: float, high: float, p: float, seeds: str, verdict_: str, metric: str) -> str:
    """The claim as the README quotes it: '0.75° (95% CI 0.50 to 1.01; p = 0.0012; 3 v 3 seeds): supported'."""
    unit = UNITS[metric]
    p_text = "n/a" if math.isnan(p) else f"{p:.2g}"
    return f"{gain:.2f}{unit} (95% CI {low:.2f} to {high:.2f}; p = {p_text}; {seeds} seeds): {verdict_}"


def evaluate_claims(claims: list[Claim], tables: list[TableResult], where: Path) -> pd.DataFrame:
    """One row per claim (CLAIM_COLUMNS); a claim on a table this report did not build is left out."""
    built = {t.spec.name: t for t in tables}
    records = []
    for claim in claims:
        result = built.get(claim.table)
        if result is None:
            continue
        at = f"{where}: claim {claim.id!r}"
        labels = [c.label for c in result.spec.columns]
        for label in claim.coefficients():
            if label not in labels:
                raise ConfigError(f"{at}: column {label!r} is not in {claim.table} (its columns: {', '.join(labels)})")
        splits = _row_splits(result, claim, at)

        def measured(metric: str) -> Comparison:
            pooled = pooled_std(result.spec, result.rows, result.learned, metric, splits)
            return contrast_of(result.spec, result.rows, result.learned, claim.coefficients(), metric, splits,
                               pooled)[0]

        main = measured(claim.metric)
        seeds = claim.seeds(main.seeds)
        own = verdict(main)
        others = []
        for metric in (m for m in METRIC_TITLES if m != claim.metric):
            other = measured(metric)
            if verdict(other) != own:
                others.append(f"{METRIC_NAMES[metric]}: {quote(other.gain, other.low, other.high, other.p_seed, seeds, verdict(other), metric)}")
        records.append({
            "id": claim.id, "says": claim.says, "table": claim.table,
            "compared": f"{claim.compared()}, {claim.row}", "metric": claim.metric, "gain": main.gain,
            "ci_low": main.low, "ci_high": main.high, "p_seed": main.p_seed, "seeds": seeds,
            "detectable": main.detectable, "verdict": own,
            "quote": quote(main.gain, main.low, main.high, main.p_seed, seeds, own, claim.metric),
            "other_metrics": "; ".join(others),
        })
    return pd.DataFrame(records, columns=CLAIM_COLUMNS)


CLAIMS_NOTE = (
    "Generated by `ablate report` from the hand-written `claims.yaml` beside it: each claim the README and the "
    "notes make, with the two columns it rests on. gain: positive = as the claim says (degrees of RMSE, "
    "percentage points of PGP; for worse claims the column's loss); 95% interval: hierarchical bootstrap over each column's seeds and the "
    "base meshes; p: the seed-level test (Welch's t on per-seed Averages, or per-seed split means for a split "
    "row); seeds: per column compared; detectable: the smallest gain that test detects at these seeds with power "
    f"0.8 (from the table's pooled seed std). Verdict: supported = the claimed direction, p below {ALPHA} and "
    "the interval clear of zero; direction only = the claimed direction, not both; not supported = the other "
    "direction, not both; contradicted = the other direction, both. Other metrics: their figures where their "
    "verdict differs from the claim's metric's."
)


def claims_markdown(frame: pd.DataFrame) -> str:
    """The whole claims.md: the method, then one row per claim (its anchor is its id)."""
    def num(value: float) -> str:
        return "n/a" if math.isnan(value) else f"{value:.2f}"

    shown = pd.DataFrame({
        "claim": [f'<a id="{row.id}"></a>{row.says}' for row in frame.itertuples()],
        "table": frame["table"], "compared": frame["compared"], "metric": frame["metric"].map(METRIC_NAMES),
        "gain [95% CI]": [f"{num(r.gain)} [{num(r.ci_low)}, {num(r.ci_high)}]" for r in frame.itertuples()],
        "p (seeds)": frame["p_seed"].map(lambda v: "n/a" if math.isnan(v) else f"{v:.2g}"),
        "seeds": frame["seeds"], "detectable": frame["detectable"].map(num), "verdict": frame["verdict"],
        "other metrics": frame["other_metrics"].replace("", "agree"),
    })
    counts = frame["verdict"].value_counts()
    tally = ", ".join(f"{counts.get(v, 0)} {v}" for v in VERDICTS)
    return "\n".join(["# Claims", "", CLAIMS_NOTE, "", f"{len(frame)} claims: {tally}.", "",
                      shown.to_markdown(index=False, stralign="left", disable_numparse=True), ""])
