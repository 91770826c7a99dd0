"""The seed-level tests and the hierarchical bootstrap (ablate.core.statistics), on simulated tables
whose true gain is known, and against direct computations."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from ablate.core.statistics import (POWER, Term, base_mesh, compare, contrast, detectable_gain, permutation_p,
                                    pooled_seed_std, seed_p, seeds_needed, split_average)
from ablate.report.tables import paired_test

# A PCPNet-like test set: 22 base meshes, the first 19 in six variants (the splits), the last 3
# (analytic shapes) in the four noise variants only: 126 clouds.
MESHES = np.array([m for m in range(22) for _ in range(6 if m < 19 else 4)])
SPLITS = np.array([s for m in range(22) for s in range(6 if m < 19 else 4)])


def simulated(rng, seeds: int, gain: float, seed_std: float, mesh_gain_std: float = 0.3, noise: float = 0.2):
    """(baseline, column), each (seeds, 126): a cloud's difficulty shared by both columns, a shift of
    the whole column per training seed (seed_std), a per-cloud wobble per seed, and a gain that
    varies between base meshes around the true ``gain`` (the population of meshes' mean)."""
    difficulty = rng.normal(12.0, 4.0, MESHES.size)
    mesh_gain = rng.normal(gain, mesh_gain_std, 22)

    def column(offset):
        return (difficulty - offset[MESHES])[None] + rng.normal(0, seed_std, (seeds, 1)) \
            + rng.normal(0, noise, (seeds, MESHES.size))
    return column(np.zeros(22)), column(mesh_gain)


def test_base_mesh_from_pcpnet_names():
    assert base_mesh("bull") == "bull"
    assert base_mesh("bull_noise_white_1.00e-02") == "bull"
    assert base_mesh("cylinder_analytic_noise_white_5.00e-02") == "cylinder_analytic"
    assert base_mesh("bull_ddist_minmax") == base_mesh("bull_ddist_minmax_layers") == "bull"
    assert base_mesh("armadillo100k_noise_white_1.00e-01") == "armadillo100k"
    assert base_mesh("rocker-arm_ddist_minmax") == "rocker-arm"


def test_split_average_is_the_tables_average():
    rng = np.random.default_rng(0)
    values = rng.normal(10, 2, (3, MESHES.size))
    frame = pd.DataFrame(values.T).assign(split=SPLITS)
    expected = frame.groupby("split").mean().mean().to_numpy()
    assert split_average(values, SPLITS) == pytest.approx(expected)


def test_seed_variance_dominating_is_not_significant_where_the_shape_test_was():
    """The seeds of the column happen to sit 0.15° below the baseline's, a shift of the whole
    column shared by all 126 clouds: the per-cloud Wilcoxon over seed-averaged clouds calls it
    significant, the seed-level test and the interval do not."""
    rng = np.random.default_rng(3)
    base, column = simulated(rng, 3, gain=0.0, seed_std=0.3, mesh_gain_std=0.0, noise=0.05)
    column = column - 0.15
    _, wilcoxon = paired_test(pd.Series(base.mean(0)), pd.Series(column.mean(0)))
    result = compare(base, column, SPLITS, MESHES)
    assert wilcoxon < 1e-6
    assert result.p_seed > 0.05 and result.significant == "no"
    assert result.low < 0 < result.high


def test_a_large_consistent_gain_is_significant():
    rng = np.random.default_rng(4)
    base, column = simulated(rng, 3, gain=0.8, seed_std=0.05, mesh_gain_std=0.1)
    result = compare(base, column, SPLITS, MESHES)
    assert result.significant == "yes" and result.p_seed < 0.01
    assert 0 < result.low < 0.8 < result.high
    assert result.gain == pytest.approx(split_average(base, SPLITS).mean() - split_average(column, SPLITS).mean())


@pytest.mark.parametrize("seeds", [3, 5])
def test_the_interval_covers_the_true_gain_in_at_least_90_percent_of_200_tables(seeds):
    rng = np.random.default_rng(seeds)
    covered = 0
    for _ in range(200):
        base, column = simulated(rng, seeds, gain=0.3, seed_std=0.15)
        result = compare(base, column, SPLITS, MESHES, draws=1000)
        covered += result.low <= 0.3 <= result.high
    assert covered >= 180


def test_higher_is_better_flips_the_gain():
    rng = np.random.default_rng(5)
    base, column = simulated(rng, 3, gain=0.5, seed_std=0.05)
    lower, higher = compare(base, column, SPLITS, MESHES), compare(base, column, SPLITS, MESHES, lower_is_better=False)
    assert higher.gain == pytest.approx(-lower.gain)
    assert higher.low == pytest.approx(-lower.high) and higher.p_seed == pytest.approx(lower.p_seed)


def test_seed_p_is_welch_and_one_sample_against_a_fixed_baseline():
    base, column = np.array([11.7, 11.8, 11.75]), np.array([11.0, 11.2, 11.1, 10.9])
    assert seed_p(base, column) == pytest.approx(stats.ttest_ind(base, column, equal_var=False).pvalue)
    assert seed_p(np.array([12.0]), column, fixed_baseline=True) == pytest.approx(
        stats.ttest_1samp(column, 12.0).pvalue)
    assert math.isnan(seed_p(base, column[:1]))  # one training run: no seed spread
    assert math.isnan(seed_p(np.array([1.0, 1.0]), np.array([2.0, 2.0])))


def test_one_seed_gives_no_interval():
    rng = np.random.default_rng(6)
    base, column = simulated(rng, 1, gain=0.5, seed_std=0.1)
    result = compare(base, column, SPLITS, MESHES)
    assert math.isnan(result.low) and math.isnan(result.p_seed) and result.significant == "n/a"


def test_permutation_p_enumerates_every_relabelling():
    base, column = np.array([3.0, 4.0, 5.0]), np.array([1.0, 2.0, 2.5])
    pooled = np.concatenate([base, column])
    observed = abs(base.mean() - column.mean())
    count = sum(abs(pooled[list(pick)].mean() - np.delete(pooled, list(pick)).mean()) >= observed - 1e-12
                for pick in itertools.combinations(range(6), 3))
    assert permutation_p(base, column) == pytest.approx(count / 20) == pytest.approx(0.1)  # its floor at 3 + 3
    assert math.isnan(permutation_p(base[:1], column))


def test_detectable_gain_has_the_power_it_claims():
    # Cohen's two-sample table: n = 20 per group detects d = 0.91 with power 0.8 at alpha 0.05.
    assert detectable_gain(1.0, 20, 20) == pytest.approx(0.909, abs=0.005)
    # Monte Carlo with the seed-level test itself at 5 + 5 seeds.
    rng = np.random.default_rng(7)
    gain = detectable_gain(0.1, 5, 5)
    hits = np.mean([seed_p(rng.normal(gain, 0.1, 5), rng.normal(0.0, 0.1, 5)) < 0.05 for _ in range(4000)])
    # Welch's test is a little less powerful than the pooled-variance t the figure assumes.
    assert POWER - 0.06 < hits < POWER + 0.02
    assert math.isnan(detectable_gain(math.nan, 3, 3)) and math.isnan(detectable_gain(0.1, 1, 1))


def test_seeds_needed_is_the_first_count_with_enough_power():
    needed = seeds_needed(0.2, 0.1)
    assert detectable_gain(0.1, needed, needed) <= 0.2 < detectable_gain(0.1, needed - 1, needed - 1)
    assert seeds_needed(0.001, 1.0) == math.inf
    fixed = seeds_needed(0.2, 0.1, fixed_baseline=True)
    assert fixed <= needed and detectable_gain(0.1, math.inf, fixed) <= 0.2


def test_pooled_seed_std():
    a, b = np.array([1.0, 2.0, 3.0]), np.array([5.0, 7.0])
    expected = math.sqrt((2 * np.var(a, ddof=1) + 1 * np.var(b, ddof=1)) / 3)
    assert pooled_seed_std([a, b, np.array([9.0])]) == pytest.approx(expected)
    assert math.isnan(pooled_seed_std([np.array([1.0])]))


def test_a_difference_of_gains_is_a_four_column_contrast():
    """'The update gains more at x4 than at x1': (base4 - upd4) - (base1 - upd1), its seed-level test
    Welch-Satterthwaite over the four columns' per-seed Averages."""
    rng = np.random.default_rng(8)
    base1, upd1 = simulated(rng, 3, gain=0.2, seed_std=0.05)
    base4, upd4 = simulated(rng, 4, gain=0.4, seed_std=0.05)
    terms = (Term(base4, 1.0), Term(upd4, -1.0), Term(base1, -1.0), Term(upd1, 1.0))
    result = contrast(terms, SPLITS, MESHES)
    gains = [compare(b, u, SPLITS, MESHES).gain for b, u in ((base4, upd4), (base1, upd1))]
    assert result.gain == pytest.approx(gains[0] - gains[1])
    averages = [split_average(t.values, SPLITS) for t in terms]
    parts = [np.var(a, ddof=1) / len(a) for a in averages]
    dof = sum(parts) ** 2 / sum(v ** 2 / (len(a) - 1) for v, a in zip(parts, averages))
    assert result.p_seed == pytest.approx(2 * stats.t.sf(abs(result.gain) / math.sqrt(sum(parts)), dof))
    assert math.isnan(result.p_permutation) and result.seeds == (4, 4, 3, 3)
    assert result.low < result.gain < result.high
