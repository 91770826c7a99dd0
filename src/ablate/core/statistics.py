"""Is one column better than another? Tests with the training run as the unit of replication.

A column of a table is a few training runs (seeds) of one configuration, each scored on the same
test clouds. The clouds are not independent draws: PCPNet's protocol makes each base mesh into up
to six clouds (noise levels, densities), and the spread between training seeds is of the size of
most gains. So the answers here treat

- the **seed** (one training run) as the unit of replication: a column's per-seed Averages are its
  sample, and the seed-level test (Welch's t on them; an exact permutation over seeds beside it)
  decides "significant";
- the **base mesh** as a cluster: the interval is a hierarchical bootstrap that resamples each
  column's seeds, then base meshes, and recomputes the paired difference of the two Averages
  (Davison & Hinkley 1997, sec. 3.8; Saravanan et al. 2020, "Application of the hierarchical
  bootstrap to multi-level data in neuroscience").

A column with one deterministic run (a classic estimator) has no seed variance: it is a fixed value
and the seed-level test is a one-sample t of the other column's seeds against it.

Shapes: ``values`` arrays are (seeds, clouds) in one column's seed order and the clouds' common
order; ``splits`` and ``meshes`` are (clouds,) integer codes.
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

__all__ = ["ALPHA", "POWER", "Comparison", "Term", "base_mesh", "compare", "contrast", "detectable_gain",
           "hierarchical_bootstrap", "interval", "permutation_p", "pooled_seed_std", "seed_p", "seeds_needed",
           "split_average"]

ALPHA = 0.05
POWER = 0.8
DRAWS = 4000
CONFIDENCE = 0.95
MAX_SEEDS = 100  # seeds_needed's search bound: past it the answer is "more than 100"

# PCPNet's cloud names: a base mesh, then a noise level or a density variant.
_VARIANT = re.compile(r"(_noise_white_[0-9.]+e[-+][0-9]+|_ddist_minmax(_layers)?)$")


def base_mesh(cloud: str) -> str:
    """The base mesh of a PCPNet-named cloud: 'bull_noise_white_1.00e-02' -> 'bull',
    'bull_ddist_minmax_layers' -> 'bull', 'bull' -> 'bull'."""
    return _VARIANT.sub("", cloud)


def split_average(values: np.ndarray, splits: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """The Average of a table column: the mean over splits of each split's mean over its clouds.

    values: (..., clouds); splits: (clouds,) codes 0..S-1; weights: (..., clouds) cluster weights
    of a bootstrap draw (None: every cloud once). Returns (...,).
    """
    onehot = (splits[:, None] == np.arange(splits.max() + 1)[None, :]).astype(float)  # (clouds, S)
    weights = np.ones_like(values) if weights is None else weights
    with np.errstate(invalid="ignore", divide="ignore"):
        per_split = ((weights * values) @ onehot) / (weights @ onehot)  # (..., S)
    return np.nanmean(per_split, axis=-1) if np.isnan(per_split).any() else per_split.mean(axis=-1)


def _inflated(values: np.ndarray) -> np.ndarray:
    """Seeds spread about their mean by sqrt(n / (n - 1)): the bootstrap of a mean over n draws has
    variance (n - 1) / n times the sample's; with 2-5 seeds that shrinks an interval by 10-30%."""
    n = len(values)
    if n < 2:
        return values
    mean = values.mean(axis=0, keepdims=True)
    return mean + math.sqrt(n / (n - 1)) * (values - mean)


@dataclass(frozen=True)
class Term:
    """One column in a contrast: its (seeds, clouds) values, its coefficient, and whether it is one
    deterministic run (a classic estimator: no seed variance)."""

    values: np.ndarray
    coefficient: float
    fixed: bool = False

    @property
    def seeds(self) -> int:
        return len(self.values)


def _pair(baseline: np.ndarray, column: np.ndarray, fixed_baseline: bool) -> tuple[Term, Term]:
    """``column`` against ``baseline`` as a contrast: baseline - column."""
    return Term(baseline, 1.0, fixed_baseline), Term(column, -1.0)


def hierarchical_bootstrap(terms: tuple[Term, ...], splits: np.ndarray, meshes: np.ndarray, draws: int = DRAWS,
                           seed: int = 0) -> np.ndarray:
    """(draws,) bootstrap values of the contrast sum_i c_i Average_i.

    Each draw resamples each column's seeds with replacement (a one-run column stays as it is),
    then the base meshes with replacement (one draw for every column: the clouds stay paired), and
    takes the contrast of the columns' split-averaged seed means.
    """
    rng = np.random.default_rng(seed)

    def seed_means(values: np.ndarray) -> np.ndarray:  # (draws, clouds)
        n = len(values)
        counts = rng.multinomial(n, np.full(n, 1.0 / n), size=draws) if n > 1 else np.ones((draws, 1))
        return counts @ _inflated(values) / n

    combined = sum(term.coefficient * seed_means(term.values) for term in terms)
    n_meshes = int(meshes.max()) + 1
    mesh_counts = rng.multinomial(n_meshes, np.full(n_meshes, 1.0 / n_meshes), size=draws)  # (draws, meshes)
    return split_average(combined, splits, mesh_counts[:, meshes].astype(float))


def _seed_parts(averages: list[np.ndarray], terms: tuple[Term, ...]) -> tuple[float, float]:
    """(variance of the contrast of seed means, its Welch-Satterthwaite degrees of freedom) from the
    per-seed Averages; the dof is NaN where a learned column has one seed."""
    parts = [(term.coefficient ** 2 * np.var(avg, ddof=1) / len(avg), len(avg) - 1)
             for avg, term in zip(averages, terms) if not term.fixed and len(avg) > 1]
    if any(not term.fixed and term.seeds < 2 for term in terms) or not parts:
        return 0.0, math.nan
    variance = sum(v for v, _ in parts)
    spread = sum(v ** 2 / dof for v, dof in parts)
    return variance, (variance ** 2 / spread if spread > 0 else float(sum(dof for _, dof in parts)))


def seed_p(baseline: np.ndarray, column: np.ndarray, fixed_baseline: bool = False) -> float:
    """Two-sided p of the seed-level test on per-seed Averages: Welch's t, or, against a
    deterministic baseline (one run, no seed variance), a one-sample t. NaN where a learned
    column has fewer than two seeds, or no seed differs from another (no spread to test against)."""
    terms = _pair(baseline[:, None], column[:, None], fixed_baseline)
    return _seed_test(baseline.mean() - column.mean(), *_seed_parts([baseline, column], terms))


def _seed_test(difference: float, variance: float, dof: float) -> float:
    if math.isnan(dof) or variance == 0:
        return math.nan
    return float(2 * stats.t.sf(abs(difference) / math.sqrt(variance), dof))


def permutation_p(baseline: np.ndarray, column: np.ndarray) -> float:
    """Exact two-sided permutation p of the difference of mean per-seed Averages, over every way of
    relabelling the pooled seeds (its smallest value is 2 / C(n_b + n_c, n_c): 0.33 with 2 + 2 seeds,
    0.1 with 3 + 3, 0.008 with 5 + 5). NaN with fewer than two seeds on either side."""
    if len(baseline) < 2 or len(column) < 2:
        return math.nan
    pooled = np.concatenate([baseline, column])
    observed = abs(baseline.mean() - column.mean())
    total = pooled.sum()
    n_b = len(baseline)
    splits = np.array(list(itertools.combinations(range(len(pooled)), n_b)))
    first = pooled[splits].sum(axis=1)
    differences = np.abs(first / n_b - (total - first) / len(column))
    return float(np.mean(differences >= observed - 1e-12 * max(1.0, observed)))


def pooled_seed_std(per_seed: list[np.ndarray]) -> float:
    """The seed standard deviation pooled over columns (each with two or more seeds), NaN if none."""
    usable = [v for v in per_seed if len(v) > 1]
    dof = sum(len(v) - 1 for v in usable)
    if not dof:
        return math.nan
    return math.sqrt(sum((len(v) - 1) * np.var(v, ddof=1) for v in usable) / dof)


def _power(gain: float, std: float, learned: tuple[tuple[float, float], ...]) -> float:
    """Power of the two-sided seed-level t test of a contrast at ``gain``, for a seed std ``std``
    shared by its learned columns, given as (coefficient, seeds) (pooled-variance approximation:
    dof = sum of seeds - 1); NaN where it cannot run."""
    dof = sum(n - 1 for _, n in learned)
    if dof < 1:
        return math.nan
    scale = std * math.sqrt(sum(c ** 2 / n for c, n in learned))
    critical = stats.t.ppf(1 - ALPHA / 2, dof)
    shift = gain / scale
    # The far tail's term is below 1e-3 for a shift >= 0 and NaN in scipy at large shifts.
    far = stats.nct.cdf(-critical, dof, shift)
    return float(stats.nct.sf(critical, dof, shift) + (0.0 if math.isnan(far) else far))


def _learned(n_baseline: float, n_column: int) -> tuple[tuple[float, float], ...]:
    """A pair's learned columns as (coefficient, seeds); n_baseline = inf: a deterministic baseline."""
    return ((-1.0, n_column),) if math.isinf(n_baseline) else ((1.0, n_baseline), (-1.0, n_column))


def _detectable(std: float, learned: tuple[tuple[float, float], ...]) -> float:
    if math.isnan(std) or std == 0 or sum(n - 1 for _, n in learned) < 1:
        return math.nan
    scale = std * math.sqrt(sum(c ** 2 / n for c, n in learned))
    # The power reaches POWER below 30 standard errors at every dof >= 1 (t(1)'s critical value is 12.7).
    return float(optimize.brentq(lambda g: _power(g, std, learned) - POWER, 1e-6 * scale, 30 * scale))


def detectable_gain(std: float, n_baseline: float, n_column: int) -> float:
    """The smallest gain the seed-level test detects with probability POWER at level ALPHA, for a
    seed std ``std`` and these seed counts (n_baseline = inf: a deterministic baseline; NaN when
    the test cannot run)."""
    return _detectable(std, _learned(n_baseline, n_column))


def seeds_needed(gain: float, std: float, fixed_baseline: bool = False) -> float:
    """Seeds per column (both columns alike, or the learned one against a deterministic baseline)
    for the seed-level test to detect ``gain`` with probability POWER; inf past MAX_SEEDS, NaN
    without a seed spread."""
    if math.isnan(std):
        return math.nan
    if std == 0:
        return 2
    for n in range(2, MAX_SEEDS + 1):
        if _power(gain, std, _learned(math.inf if fixed_baseline else n, n)) >= POWER:
            return n
    return math.inf


def interval(gain: float, boot: np.ndarray, seed_variance: float, seed_dof: float, meshes: int
             ) -> tuple[float, float]:
    """The gain's CONFIDENCE interval: gain ± t times the hierarchical bootstrap's standard error,
    the t's degrees of freedom Satterthwaite's for the error's two parts, the seeds' (variance
    ``seed_variance`` of the contrast of seed means, ``seed_dof``) and the base meshes' (the rest,
    meshes - 1). Not the bootstrap's own percentiles: with 2-3 seeds a percentile interval covers
    the true gain in only 85-90% of simulated tables (tests/core/), since the seed variance is
    itself estimated from 2-3 numbers. NaN without a seed spread."""
    if math.isnan(seed_dof):
        return math.nan, math.nan
    total = float(np.var(boot, ddof=1))
    seeds = min(seed_variance, total)
    mesh = total - seeds
    parts = seeds ** 2 / seed_dof + mesh ** 2 / max(meshes - 1, 1)
    dof = total ** 2 / parts if parts > 0 else math.inf
    half = stats.t.ppf(1 - (1 - CONFIDENCE) / 2, dof) * math.sqrt(total)
    return gain - half, gain + half


@dataclass(frozen=True)
class Comparison:
    """A contrast of columns on one metric, most often one column against its baseline (gain:
    positive = the column is better)."""

    gain: float
    low: float  # the gain's CONFIDENCE interval, hierarchical bootstrap
    high: float
    p_seed: float  # seed-level test: decides "significant"
    p_permutation: float  # NaN unless two learned columns
    detectable: float  # the smallest gain detectable at these seeds (from the pooled seed std)
    seeds: tuple[int, ...]  # per column, in the contrast's order

    @property
    def significant(self) -> str:
        return "n/a" if math.isnan(self.p_seed) else ("yes" if self.p_seed < ALPHA else "no")


def contrast(terms: tuple[Term, ...], splits: np.ndarray, meshes: np.ndarray, lower_is_better: bool = True,
             pooled_std: float = math.nan, draws: int = DRAWS) -> Comparison:
    """The contrast sum_i c_i Average_i of columns scored on the same clouds (each term's values
    (seeds, clouds)); its sign flipped where higher is better, so that positive is a gain. A
    difference of two gains (column A over its baseline against column B over its) is four terms.

    pooled_std: the table's pooled seed std of the Average, for the detectable gain.
    """
    sign = 1.0 if lower_is_better else -1.0
    averages = [split_average(term.values, splits) for term in terms]
    raw = sum(term.coefficient * avg.mean() for term, avg in zip(terms, averages))
    variance, dof = _seed_parts(averages, terms)
    low, high = interval(sign * raw, sign * hierarchical_bootstrap(terms, splits, meshes, draws), variance, dof,
                         int(meshes.max()) + 1)
    learned = [(i, term) for i, term in enumerate(terms) if not term.fixed]
    two = len(terms) == 2 and len(learned) == 2
    permutation = permutation_p(*averages) if two else math.nan
    detectable = _detectable(pooled_std, tuple((term.coefficient, term.seeds) for _, term in learned))
    return Comparison(float(sign * raw), float(low), float(high), _seed_test(raw, variance, dof), permutation,
                      detectable, tuple(term.seeds for term in terms))


def compare(baseline: np.ndarray, column: np.ndarray, splits: np.ndarray, meshes: np.ndarray,
            lower_is_better: bool = True, fixed_baseline: bool = False, pooled_std: float = math.nan,
            draws: int = DRAWS) -> Comparison:
    """``column`` against ``baseline`` (each (seeds, clouds) on the same clouds); fixed_baseline:
    the baseline is one deterministic run (a classic estimator)."""
    return contrast(_pair(baseline, column, fixed_baseline), splits, meshes, lower_is_better, pooled_std, draws)
