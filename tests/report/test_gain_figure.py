"""The gain figure of a table whose columns declare ``series`` and ``x`` (Table 7's): its numbers,
its files, and the one-line refusals of bad ``series``/``x`` keys."""

from __future__ import annotations

import math

import matplotlib.image
import numpy as np
import pandas as pd
import pytest

from ablate.config import ConfigError
from ablate.report import build_report
from ablate.report.figures import GainPoint, gain_series, seed_gains, write_figure
from ablate.report.spec import Column, TableConfig, TableSpec, override_key
from ablate.report.tables import TableResult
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
                       pd.DataFrame())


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


def test_a_table_without_x_has_no_gain_figure(tmp_path):
    result = _result({"b": {0: 12.0}, "c": {0: 11.0}}, (Column("b", ()), Column("c", (), "b")))
    assert gain_series(result) == {}
    assert [p.name for p in write_figure(result, tmp_path)] == ["t.png", "t.pdf"]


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
