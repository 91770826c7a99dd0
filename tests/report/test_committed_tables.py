"""The table files reproduce the committed Tables 1-3 exactly, from the committed results."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ablate.report import build_report
from support import REPO

DATA = Path(__file__).parent / "data"
# The runs behind Tables 1-3 as they were committed (by the Python table specs of commit 0779bd6).
COMMIT = "d46d50d84b78d7e3e0959b61b460bc2858ac50b7"


@pytest.fixture(scope="module")
def rebuilt(tmp_path_factory) -> Path:
    results = pd.read_csv(REPO / "reports" / "results.csv", dtype=str, keep_default_na=False)
    tmp = tmp_path_factory.mktemp("committed")
    results[results["git_commit"] == COMMIT].to_csv(tmp / "results.csv", index=False)
    build_report(None, tmp / "out", from_csv=tmp / "results.csv", tables=["table1", "table2", "table3"])
    return tmp / "out"


@pytest.mark.parametrize("name", ["table1", "table2", "table3"])
def test_tables_1_to_3_have_the_committed_numbers(rebuilt, name):
    committed = pd.read_csv(DATA / f"committed_{name}.csv", keep_default_na=False)
    ours = pd.read_csv(rebuilt / f"{name}.csv", keep_default_na=False)
    # Columns added to a table since that commit (Table 1's other learned families) are not in it.
    ours = ours[ours["column"].isin(committed["column"])].reset_index(drop=True).astype(committed.dtypes.to_dict())
    assert len(committed) > 200
    # PGP's means are now taken in percent, not taken as fractions and then scaled: the same numbers
    # to within rounding in the last of 16 digits. An empty cell (no run) must stay empty.
    numbers = ["mean", "std"]
    pd.testing.assert_frame_equal(ours.drop(columns=numbers), committed.drop(columns=numbers))
    for column in numbers:
        assert (ours[column] == "").equals(committed[column] == ""), column
        filled = committed[column] != ""
        np.testing.assert_allclose(ours.loc[filled, column].astype(float), committed.loc[filled, column].astype(float),
                                   rtol=1e-12, err_msg=column)
