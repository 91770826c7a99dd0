"""Claims as data (ablate.report.claims): the file, the verdicts, and the README quoting them."""

from __future__ import annotations

import math
import re

import numpy as np
import pandas as pd
import pytest

from ablate.core.config import ConfigError
from ablate.core.statistics import Comparison
from ablate.report import build_report
from ablate.report.claims import quote, read_claims, verdict
from runfolders import write_runs_tree
from support import REPO

CLAIMS = """claims:
  - {id: full-256, says: the full method beats DeepFit, table: table3, column: 256 +update+top-k, against: 256 baseline}
  - {id: pca-worse, says: PCA trails the full method, table: table1, column: PCA small, against: Ours 256, expect: worse}
  - {id: full-none, says: the full method wins without noise, table: table3, column: 256 +update+top-k,
     against: 256 baseline, row: "None"}
"""


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    root = tmp_path_factory.mktemp("claims")
    out = root / "reports"
    out.mkdir()
    (out / "claims.yaml").write_text(CLAIMS)
    build_report(write_runs_tree(root), out)
    return out


def _comparison(gain, low, high, p):
    return Comparison(gain, low, high, p, math.nan, math.nan, (3, 3))


def test_verdicts():
    assert verdict(_comparison(0.5, 0.2, 0.8, 0.01)) == "supported"
    assert verdict(_comparison(0.5, -0.1, 1.1, 0.01)) == "direction only"  # the interval reaches zero
    assert verdict(_comparison(0.5, 0.2, 0.8, 0.2)) == "direction only"  # the seeds do not settle it
    assert verdict(_comparison(-0.5, -1.1, 0.1, 0.2)) == "not supported"
    assert verdict(_comparison(-0.5, -0.8, -0.2, 0.01)) == "contradicted"
    assert verdict(_comparison(math.nan, math.nan, math.nan, math.nan)) == "not supported"


def test_the_report_writes_each_claims_gain_test_and_verdict(report):
    frame = pd.read_csv(report / "claims.csv", keep_default_na=False).set_index("id")
    # Ours 256 at 14 and 16 against the baseline's 17 and 17 (runfolders.py): 2° better, but two seeds
    # that far apart cannot tell it from zero.
    full = frame.loc["full-256"]
    assert full["gain"] == pytest.approx(2.0) and full["seeds"] == "2 v 2"
    assert full["verdict"] == "direction only" and full["p_seed"] > 0.05
    # "worse": the gain is the column's loss, so positive where the claim holds (PCA small 19 vs 15).
    pca = frame.loc["pca-worse"]
    assert pca["gain"] == pytest.approx(4.0) and pca["seeds"] == "1 v 2"
    assert frame.loc["full-none", "compared"].endswith(", None")
    md = (report / "claims.md").read_text()
    assert '<a id="full-256"></a>the full method beats DeepFit' in md and "3 claims:" in md
    assert "[claims.md](claims.md)" in (report / "README.md").read_text()


@pytest.mark.parametrize("text, message", [
    ("claims: 3", "expected a mapping with a `claims:` list"),
    ("claims:\n  - {id: a, says: s, table: table3, column: x, against: y, colour: red}", "unknown key 'colour'"),
    ("claims:\n  - {id: a, says: s, table: table3, column: x}", "against = None: expected a non-empty text"),
    ("claims:\n  - {id: a, says: s, table: table3, column: x, against: y, expect: bigger}", "expected better or worse"),
    ("claims:\n  - {id: a, says: s, table: t, column: x, against: y}\n  - {id: a, says: s, table: t, column: x, against: y}",
     "the id appears twice"),
])
def test_a_malformed_claims_file_is_one_line_naming_it(tmp_path, text, message):
    path = tmp_path / "claims.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=re.escape(message)) as err:
        read_claims(path)
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_a_claim_on_a_column_the_table_lacks_names_the_columns(tmp_path):
    out = tmp_path / "reports"
    out.mkdir()
    (out / "claims.yaml").write_text("claims:\n  - {id: a, says: s, table: table3, column: 256 +nothing, "
                                     "against: 256 baseline}\n")
    with pytest.raises(ConfigError, match=r"claim 'a': column '256 \+nothing' is not in table3 \(its columns: 256 baseline"):
        build_report(write_runs_tree(tmp_path), out)


# The README's results section quotes claims as links into reports/claims.md: [QUOTE](reports/claims.md#ID).
LINK = re.compile(r"\[([^\]]+)\]\((reports/(?:procedural/|default/)?claims\.md)#([\w-]+)\)")


def _results_section() -> str:
    text = (REPO / "README.md").read_text()
    start = text.index("## Results on the mesh benchmark")
    end = text.find("\n## ", start + 1)
    return text[start:] if end < 0 else text[start:end]


def test_every_figure_the_readme_results_quote_is_the_generated_one():
    section = _results_section()
    assert len(LINK.findall(section)) >= 8
    for text, target, claim in LINK.findall((REPO / "README.md").read_text()):  # the main job's too
        frame = pd.read_csv(REPO / target.replace(".md", ".csv"), keep_default_na=False).set_index("id")
        assert claim in frame.index, f"README quotes claim {claim!r}, which {target} lacks"
        row = frame.loc[claim]
        expected = quote(*(float(row[k]) if row[k] != "" else math.nan for k in ("gain", "ci_low", "ci_high", "p_seed")),
                         row["seeds"], row["verdict"], row["metric"])
        assert text == expected == row["quote"], f"README's {claim}: {text!r}, claims file: {expected!r}"
    # No result outside a quote: angles, PGP points and p-values come from claims.md alone.
    outside = LINK.sub("", section)
    figures = re.findall(r".{0,30}(?:\d\s*°|\bp\s*[=<]\s*\d|\d\s*pp\b).{0,10}", outside)
    assert not figures


@pytest.mark.slow
@pytest.mark.parametrize("folder", ["reports", "reports/default"])
def test_the_committed_claims_rebuild_from_the_committed_results(tmp_path, folder):
    out, committed = tmp_path / "out", REPO / folder
    out.mkdir()
    (out / "claims.yaml").write_bytes((committed / "claims.yaml").read_bytes())
    build_report(None, out, from_csv=committed / "results.csv")
    assert (out / "claims.csv").read_text() == (committed / "claims.csv").read_text()
    assert (out / "claims.md").read_text() == (committed / "claims.md").read_text()
    assert np.isfinite(pd.read_csv(out / "claims.csv")["gain"]).all()


def test_the_notes_verdicts_are_the_claims_files():
    """reports/notes.md names a claim as [VERDICT](claims.md#ID): each verdict is the one claims.md gives."""
    notes = (REPO / "reports" / "notes.md").read_text()
    links = re.findall(r"\[([^\]]+)\]\(((?:procedural/|default/)?claims\.md)#([\w-]+)\)", notes)
    assert len(links) >= 20
    for text, target, claim in links:
        frame = pd.read_csv(REPO / "reports" / target.replace(".md", ".csv"), keep_default_na=False).set_index("id")
        assert frame.loc[claim, "verdict"] == text, f"notes.md calls {claim} {text!r}; {target}: {frame.loc[claim, 'verdict']!r}"
