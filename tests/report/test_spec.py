"""Table files: parsed into specs, malformed ones refused in one line naming the file and key."""

from __future__ import annotations

import pytest

from ablate.core.config import ConfigError
from ablate.report.selectors import Column, TableConfig

GOOD = {"label": "a", "overrides": ["+experiment=baseline"]}


def write_table(tmp_path, body: str):
    (tmp_path / "table").mkdir(exist_ok=True)
    header = "" if body.startswith("#") else "# @package _global_\n"
    (tmp_path / "table" / "bad.yaml").write_text(header + body)
    return TableConfig([tmp_path])


def test_the_shipped_tables_parse():
    config = TableConfig()
    assert config.names() == ["table1", "table2", "table3", "table4", "table5", "table6", "table7", "table8"]
    table3 = config.table("table3")
    assert table3.seeds == (0, 1, 2, 3, 4) and table3.improvement_row
    assert [c.baseline for c in table3.columns][:2] == [None, "256 baseline"]
    assert config.table("table1").references[0].label == "HoughCNN"


@pytest.mark.parametrize("body, message", [
    ("table:\n  title: t\n  seeds: [0]\n  columns: [{label: a, overrides: [x=1], colour: red}]\n",
     "table/bad.yaml: table.columns[0]: unknown key(s) ['colour']"),
    ("table:\n  title: t\n  seeds: [0]\n  columns: [{label: a, overrides: [+experiment=baseline], baseline: z}]\n",
     "table/bad.yaml: column 'a': 'z' (its baseline or tested_against) is not a column label"),
    ("table:\n  title: t\n  seeds: [0]\n  columns: [{label: a, overrides: [], tested_against: [b]}]\n",
     "table/bad.yaml: column 'a': 'b' (its baseline or tested_against) is not a column label"),
    ("table:\n  title: t\n  seeds: [0]\n  columns: [{label: a, overrides: [], tested_against: b}]\n",
     "table/bad.yaml: table.columns[0].tested_against = 'b': expected a list of column labels"),
    ("table:\n  title: t\n  seeds: [0]\n  columns: [{label: a, overrides: []}, "
     "{label: b, overrides: [], baseline: a, tested_against: [a]}]\n",
     "table/bad.yaml: column 'b': a column is named twice"),
    ("table:\n  title: t\n  seeds: [0]\n  columns: [{label: a, overrides: [+experiment=baseline], paper: [1, 2]}]\n",
     "table/bad.yaml: table.columns[0].paper = [1, 2]: expected 7 numbers"),
    ("table:\n  title: t\n  seeds: [0]\n  columns: [{label: a, overrides: [x=1]}, {label: a, overrides: [x=2]}]\n",
     "table/bad.yaml: column label(s) ['a'] appear more than once"),
    ("table:\n  title: t\n  seeds: [-1]\n  columns: [{label: a, overrides: [x=1]}]\n",
     "table/bad.yaml: table.seeds = [-1]: expected a non-empty list of integers >= 0"),
    ("table:\n  title: t\n  seeds: [0]\n  columns: [{label: a, overrides: baseline}]\n",
     "table/bad.yaml: table.columns[0].overrides = 'baseline': expected a list of key=value overrides"),
    ("table:\n  seeds: [0]\n  columns: []\n", "table/bad.yaml: table.title = None: expected str"),
    ("title: t\n", "table/bad.yaml: expected a `table:` section"),
    ("# no package line\ntable:\n  title: t\n", "table/bad.yaml: the file's first line must be `# @package _global_`"),
    ("table:\n  title: t\n  seeds: [0]\n  columns: [{label: a, overrides: [+experiment=baseline, seed=5]}]\n",
     "table/bad.yaml: table.columns[0].overrides sets seed; the table's seeds are table.seeds"),
    ("table:\n  title: t\n  seeds: [0, 0]\n  columns: [{label: a, overrides: []}]\n",
     "table/bad.yaml: table.seeds = [0, 0]: a seed appears twice"),
    ("table:\n  title: t\n  seeds: [0]\n  columns: [{label: a, overrides: [], baseline: a}]\n",
     "table/bad.yaml: column 'a' is tested against itself"),
    ("table:\n  title: ${oops}\n  seeds: [0]\n  columns: [{label: a, overrides: []}]\n",
     "table/bad.yaml: Interpolation key 'oops' not found"),
])
def test_malformed_table_files_are_refused_in_one_line(tmp_path, body, message):
    with pytest.raises(ConfigError) as err:
        write_table(tmp_path, body).table("bad")
    assert str(err.value).startswith(message) and "\n" not in str(err.value)


def test_an_unknown_table_or_a_bad_column_override_is_named():
    config = TableConfig()
    with pytest.raises(ConfigError, match="overrides \\+table=nope: .*table/nope"):
        config.table("nope")
    with pytest.raises(ConfigError, match="weighting=softmax"):
        config.selector(Column("x", ("+experiment=baseline", "weighting=softmax")), "procedural", "cpu", 0)


def test_selector_is_what_the_runner_records():
    config = TableConfig()
    topk = config.selector(Column("x", ("+experiment=topk", "k=30")), "meshes", "cpu", 1)
    assert topk.choices["selection"] == "topk" and topk.settings["selection.k"] == "30"
    assert topk.settings["datamodule.seed"] == "1" and topk.learned
    # k on a run that selects nothing is not one of its settings (it is the same run).
    base = config.selector(Column("x", ("+experiment=baseline", "k=30")), "meshes", "cpu", 1)
    assert "selection.k" not in base.settings
    assert base == config.selector(Column("y", ("+experiment=baseline",)), "meshes", "cpu", 1)
    assert not config.selector(Column("p", ("+experiment=pca",)), "meshes", "cpu", 0).learned


@pytest.mark.parametrize("overrides", [("+experiment=full", "k=50"), ("+experiment=pca",),
                                       ("+experiment=deepfit_release", "datamodule.seed=7")])
def test_one_composition_per_column_gives_each_seed_what_composing_it_gives(overrides):
    """The report composes a column once and sets the seed; the runner composes ``seed=S``."""
    from hydra import compose, initialize_config_dir

    from ablate.core.config import CONF_DIR
    from ablate.runs.catalogue import canonical
    from ablate.runs.resolvers import register_resolvers
    from ablate.runs.identity import flat_settings, identity_inputs, selected_choices

    config = TableConfig()
    register_resolvers()
    for seed in (0, 3, 1):
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            cfg = compose("config", overrides=["data=meshes", "budget=cpu", *overrides, f"seed={seed}"],
                          return_hydra_config=True)
        selector = config.selector(Column("x", overrides), "meshes", "cpu", seed)
        assert selector.choices == selected_choices(dict(cfg.hydra.runtime.choices))
        assert selector.settings == {k: canonical(v) for k, v in flat_settings(identity_inputs(cfg)).items()}
