"""A table's figures: the per-table figure (every measured column, the broken axis around an
outlier, the per-split heat map with readable split names), and the gain figure of a table whose
columns declare ``series`` and ``x`` (Table 7's): its numbers, its files, and the one-line
refusals of bad ``series``/``x`` keys."""

from __future__ import annotations

import math

import matplotlib.image
import numpy as np
import pandas as pd
import pytest

from ablate.core.config import ConfigError
from ablate.core.splits import SPLIT_LABELS
from ablate.report import build_report
from ablate.runs.catalogue import SPLITS, canonical
from ablate.report.figures import GainPoint, axis_break, figure_of, gain_series, seed_gains, figure_files
from ablate.report.selectors import Column, Selector, TableConfig, TableSpec, override_key
from ablate.report.tables import TableResult, build_table
from runfolders import write_run

TABLE = """# @package _global_
table:
  title: "gains"
  seeds: [0, 1]
  x_label: "training length"
  x_log: true
  x_suffix: x
  columns:
    - {label: base x1, overrides: [+experiment=baseline, train_scale=1]}
    - {label: upd x1, overrides: [+experiment=update, train_scale=1], baseline: base x1, series: upd, x: 1}
    - {label: topk x1, overrides: [+experiment=topk, k=50, train_scale=1], baseline: base x1, series: topk, x: 1}
    - {label: base x4, overrides: [+experiment=baseline, train_scale=4]}
    - {label: upd x4, overrides: [+experiment=update, train_scale=4], baseline: base x4, series: upd, x: 4}
"""


def _picture(path) -> np.ndarray:
    """The image of a PNG, checked to be a real picture: several colours, not one flat fill."""
    image = matplotlib.image.imread(path)
    assert image.shape[0] > 200 and image.shape[1] > 200
    assert len(np.unique(image.reshape(-1, image.shape[-1]), axis=0)) > 50
    return image


@pytest.fixture
def gains_report(tmp_path):
    """Baseline x1 at 12.0 / 12.2 (seeds 0 / 1), +update x1 at 11.5 / 11.9: gains 0.5 and 0.3.
    Baseline x4 at seed 0 only (12.0), +update x4 at 11.0 at both seeds: one paired seed, gain 1.0.
    top-k: no runs."""
    root = tmp_path / "runs"
    for seed, (base, update) in enumerate(((12.0, 11.5), (12.2, 11.9))):
        write_run(root, f"meshes/cpu/baseline/x1-s{seed}", ["+experiment=baseline", "train_scale=1"], seed, base)
        write_run(root, f"meshes/cpu/update/x1-s{seed}", ["+experiment=update", "train_scale=1"], seed, update)
        write_run(root, f"meshes/cpu/update/x4-s{seed}", ["+experiment=update", "train_scale=4"], seed, 11.0)
    write_run(root, "meshes/cpu/baseline/x4-s0", ["+experiment=baseline", "train_scale=4"], 0, 12.0)
    (tmp_path / "conf" / "table").mkdir(parents=True)
    (tmp_path / "conf" / "table" / "gains.yaml").write_text(TABLE)
    return build_report(root, tmp_path / "out", tables=["gains"], config_dirs=[tmp_path / "conf"])


def test_the_gain_figure_plots_each_series_gain_over_its_baseline(gains_report, tmp_path):
    result = gains_report.tables[0]
    lines = gain_series(result)
    assert list(lines) == ["upd", "topk"]  # the columns' order; top-k has no point yet
    assert lines["topk"] == []
    (x1, x4) = lines["upd"]
    assert (x1.x, x1.n) == (1.0, 2) and x1.mean == pytest.approx(0.4) and x1.std == pytest.approx(math.sqrt(0.02))
    assert (x4.x, x4.n) == (4.0, 1) and x4.mean == pytest.approx(1.0) and math.isnan(x4.std)
    out = tmp_path / "out"
    assert {out / "gains_gain.png", out / "gains_gain.pdf"} <= set(gains_report.files)
    _picture(out / "gains_gain.png")
    assert (out / "gains_gain.pdf").read_bytes().startswith(b"%PDF")


def _result(per_seed: dict[str, dict[int, float]], columns: tuple[Column, ...]) -> TableResult:
    spec = TableSpec("t", "t", columns, seeds=(0, 1, 2))
    return TableResult(spec, {}, pd.DataFrame(), {k: pd.Series(v, dtype=float) for k, v in per_seed.items()},
                       pd.DataFrame(), {}, {})


def test_gains_pair_seeds_and_skip_empty_cells():
    columns = (Column("b", ()), Column("c", (), "b", series="s", x=16.0), Column("d", (), "b", series="s", x=2.0),
               Column("e", (), "b", series="s", x=8.0))
    result = _result({"b": {0: 12.0, 1: 12.2, 2: math.nan}, "c": {0: 11.5, 1: 11.9, 2: 11.0},
                      "d": {1: 13.2}, "e": {}}, columns)
    # Seed 2 of c has no baseline to pair with; e has no run: no point. Points in x order.
    assert gain_series(result) == {"s": [GainPoint(2.0, pytest.approx(-1.0), pytest.approx(math.nan, nan_ok=True), 1),
                                         GainPoint(16.0, pytest.approx(0.4), pytest.approx(0.1414, abs=1e-4), 2)]}
    assert seed_gains(pd.Series({0: 1.0}), pd.Series({1: 0.5})).empty
    # Another method's result has no seed: it is paired with every seed of the other side.
    seedless = pd.Series([12.0], index=pd.Index([math.nan]))
    assert seed_gains(seedless, pd.Series({0: 11.5, 1: 11.9})).to_dict() == {0: pytest.approx(0.5), 1: pytest.approx(0.1)}


def _built(levels: dict[str, list[float]], paper: dict[str, float] | None = None) -> TableResult:
    """A table built as the report builds it: column LABEL's run at seed s has every split's RMSE
    at levels[LABEL][s] (one shape a split); an empty list is a column without runs;
    paper: LABEL -> the paper's Average."""
    paper = paper or {}
    columns = tuple(Column(label, (f"+experiment={label}",), paper=(*[1.0] * len(SPLITS), paper[label])
                           if label in paper else None) for label in levels)
    rows = [{"experiment": label, "learned": canonical(True), "seed": seed, "split": split, "shape": f"s_{split}",
             "rmse": level, "pgp5_percent": 50.0, "pgp10_percent": 50.0, "n_points": 100, "run_dir": f"{label}-s{seed}",
             "finished": "2025", "git_commit": "c0ffee"}
            for label, seeds in levels.items() for seed, level in enumerate(seeds) for split in SPLITS]
    spec = TableSpec("t", "t", columns, seeds=(0, 1))
    return build_table(spec, pd.DataFrame(rows),
                       lambda column, seed: Selector({"experiment": column.label}, {"learned": canonical(True)}))


def _texts(ax) -> list[str]:
    return [t.get_text() for t in ax.texts]


def test_a_table_without_x_has_no_gain_figure(tmp_path):
    result = _built({"b": [12.0, 12.2], "c": [11.0, 11.2]})
    assert gain_series(result) == {}
    files = figure_files(result)
    assert list(files) == ["t.png", "t.pdf"]
    (tmp_path / "t.png").write_bytes(files["t.png"])
    _picture(tmp_path / "t.png")


def test_every_measured_column_is_a_point_and_a_heat_map_column():
    """One point per measured column, one without runs included (marked), and a heat map row per
    split under its readable name; the paper's reference-only columns are not drawn."""
    result = _built({"base": [11.8, 11.6], "upd": [11.5, 11.3], "none": []}, paper={"base": 11.8})
    fig = figure_of(result)
    average, heat = fig.axes[0], fig.axes[1]
    points = average.containers[0].lines[0]  # the errorbar's markers
    assert list(points.get_xdata()) == [0, 1, 2]
    assert np.allclose(points.get_ydata()[:2], [11.7, 11.4]) and np.isnan(points.get_ydata()[2])
    assert _texts(average) == ["no run"]
    assert [t.get_text() for t in heat.get_xticklabels()] == ["base", "upd", "none"]
    assert [t.get_text() for t in heat.get_yticklabels()] == [SPLIT_LABELS[s] for s in SPLITS] + ["Average"]
    assert heat.images[0].get_array().shape == (len(SPLITS) + 1, 3)
    cells = _texts(heat)
    assert cells[:3] == ["11.70", "11.40", "—"] and cells[-3:] == ["11.70", "11.40", "—"]
    # The best of a row is bold, as in the tables.
    assert [t.get_fontweight() for t in heat.texts[:3]] == ["normal", "bold", "normal"]
    crosses = [line for line in average.lines if line.get_marker() == "x"]
    assert len(crosses) == 1 and crosses[0].get_ydata()[0] == 11.8


def test_an_outlier_breaks_the_axis_and_carries_its_value():
    """Table 6's case: one column ~5 degrees above the others gets a panel of its own, annotated
    with its value, and the others a panel where their tenths of a degree show."""
    result = _built({"a": [11.7, 11.8], "b": [11.6, 11.6], "c": [11.9, 12.1], "far": [14.0, 20.0]})
    fig = figure_of(result)
    high, low = fig.axes[0], fig.axes[1]
    assert low.get_ylim()[0] < 11.6 and 12.1 < low.get_ylim()[1] < 12.4  # 0.1 degree: > 1/8 of the panel
    assert high.get_ylim()[0] > low.get_ylim()[1] and high.get_ylim()[0] < 14.0 and high.get_ylim()[1] > 20.0
    assert _texts(high) == ["17.00 ± 4.24"]
    assert not high.spines["bottom"].get_visible() and not low.spines["top"].get_visible()
    # Without the outlier the axis is one panel: the figure has it and the heat map.
    assert len(figure_of(_built({"a": [11.7, 11.8], "b": [11.6, 11.6]})).axes) == 3  # + the heat map's colour bar


def test_classic_columns_far_above_the_learned_ones_break_the_axis():
    """Table 1's case: two learned columns and their paper crosses near 11, classic ones 13-22."""
    levels = {"ours 256": [11.0, 10.9], "ours 512": [11.1, 11.2], "pca": [20.9], "jet": [13.6]}  # classic: one run
    result = _built(levels, paper={"ours 256": 11.18, "ours 512": 11.13, "pca": 21.97, "jet": 16.29})
    high, low = figure_of(result).axes[:2]
    assert 11.18 < low.get_ylim()[1] < 11.5 and high.get_ylim()[0] < 13.6
    assert sorted(_texts(high)) == ["13.60", "20.90"]


@pytest.mark.parametrize("values, expected", [
    ([11.0, 11.1, 11.2, 17.0], (11.2, 17.0)),  # one far outlier
    ([11.0, 11.1, 11.2, 13.6, 15.0, 21.0], (11.2, 13.6)),  # a tight group below a spread one
    ([11.0, 12.5, 14.0, 15.5, 17.0], None),  # evenly spaced: no gap stands out
    ([11.0, 11.1, 11.2, 13.5], None),  # within BREAK_RANGE: tenths show on one axis
    ([11.0, 11.6, 12.7, 17.0], (12.7, 17.0)),  # the first gap (11.0-11.6) is too small a share
    ([5.0, 11.0, 11.1], None),  # a single value below a gap is not a group
    ([11.0, math.nan, 11.1, 17.0], (11.1, 17.0)),  # NaN (a column without runs) is left out
])
def test_axis_break(values, expected):
    assert axis_break(values) == expected


def test_table7_declares_each_gain_point_once():
    """Every non-baseline column of Table 7 is a point: its series is its label without the
    training length, its x that length (the column's train_scale); the baselines are none."""
    spec = TableConfig().table("table7")
    assert spec.x_log and spec.x_suffix == "x" and spec.x_label.startswith("training length")
    for column in spec.columns:
        scale = next(o.split("=")[1] for o in column.overrides if override_key(o) == "train_scale")
        if column.baseline is None:
            assert column.series is None and column.x is None
        else:
            assert column.x == float(scale) and f"{column.series} x{scale}" == column.label


HEAD = "# @package _global_\ntable:\n  title: t\n  seeds: [0]\n"
BASE = "{label: b, overrides: [+experiment=baseline]}"


@pytest.mark.parametrize("body, message", [
    (f"  columns: [{BASE}, {{label: a, overrides: [], baseline: b, series: s, x: 0}}]\n",
     "table/bad.yaml: table.columns[1].x = 0: expected a positive number"),
    (f"  columns: [{BASE}, {{label: a, overrides: [], baseline: b, series: s, x: 4x}}]\n",
     "table/bad.yaml: table.columns[1].x = '4x': expected a positive number"),
    (f"  columns: [{BASE}, {{label: a, overrides: [], baseline: b, series: s, x: true}}]\n",
     "table/bad.yaml: table.columns[1].x = True: expected a positive number"),
    (f"  columns: [{BASE}, {{label: a, overrides: [], baseline: b, series: '', x: 1}}]\n",
     "table/bad.yaml: table.columns[1].series = '': expected a non-empty text"),
    (f"  columns: [{BASE}, {{label: a, overrides: [], baseline: b, series: [s], x: 1}}]\n",
     "table/bad.yaml: table.columns[1].series = ['s']: expected a non-empty text"),
    (f"  columns: [{BASE}, {{label: a, overrides: [], baseline: b, x: 1}}]\n",
     "table/bad.yaml: table.columns[1]: x needs a series"),
    (f"  columns: [{BASE}, {{label: a, overrides: [], series: s, x: 1}}]\n",
     "table/bad.yaml: table.columns[1]: x needs a baseline"),
    (f"  columns: [{BASE}, {{label: a, overrides: [], baseline: b, series: s}}]\n",
     "table/bad.yaml: table.columns[1]: series needs an x"),
    (f"  columns: [{BASE}, {{label: a, overrides: [], baseline: b, series: s, x: 1}},"
     " {label: c, overrides: [], baseline: b, series: s, x: 1.0}]\n",
     "table/bad.yaml: series s at x = 1: more than one column"),
    (f"  x_log: 1\n  columns: [{BASE}]\n", "table/bad.yaml: table.x_log = 1: expected true or false"),
    (f"  x_label: ''\n  columns: [{BASE}]\n", "table/bad.yaml: table.x_label = '': expected a non-empty text"),
    (f"  x_suffix: 2\n  columns: [{BASE}]\n", "table/bad.yaml: table.x_suffix = 2: expected a text"),
    (f"  columns: [{BASE}]\n  references: [{{label: r, paper: [1, 2, 3, 4, 5, 6, 7], x: 1}}]\n",
     "table/bad.yaml: table.references[0]: unknown key(s) ['x']"),
])
def test_bad_series_and_x_are_refused_in_one_line(tmp_path, body, message):
    (tmp_path / "table").mkdir()
    (tmp_path / "table" / "bad.yaml").write_text(HEAD + body)
    with pytest.raises(ConfigError) as err:
        TableConfig([tmp_path]).table("bad")
    assert str(err.value).startswith(message) and "\n" not in str(err.value)
