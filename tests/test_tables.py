"""Table 1 against the paper: the Re_T0 = 5 column within 0.5%, the others reported honestly."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from hcsflow import paper
from hcsflow.kinetic import hcst
from hcsflow.tables import table1_dataset, table1_frame, table1_summary


@pytest.fixture(scope="module")
def table() -> pd.DataFrame:
    return table1_frame(table1_dataset())


def test_table1_has_all_18_entries(table):
    assert len(table) == 18
    assert set(table.columns) >= {"phi", "restitution", "re_t0", "t_inf", "t_inf_paper",
                                  "rel_diff", "note"}
    assert table["t_inf_paper"].notna().all()


@pytest.mark.parametrize("phi", [0.1, 0.2, 0.3])
@pytest.mark.parametrize("restitution", [0.9, 0.8])
def test_re5_column_matches_paper(table, phi, restitution):
    row = table[(table.phi == phi) & (table.restitution == restitution) & (table.re_t0 == 5)]
    assert abs(float(row.rel_diff.iloc[0])) < 0.005
    assert "agrees" in row.note.iloc[0]


def test_other_columns_are_computed_at_stated_re_and_flagged(table):
    for _, row in table[table.re_t0 != 5].iterrows():
        assert row.t_inf == pytest.approx(
            hcst.frozen_time(row.phi, row.restitution, row.re_t0), rel=1e-12)
        assert "differs" in row.note
    typo = table[(table.phi == 0.3) & (table.restitution == 0.8) & (table.re_t0 == 10)]
    assert "typo" in typo.note.iloc[0]


def test_implied_re_t0_reproduces_printed_value(table):
    for _, row in table.iterrows():
        t = hcst.frozen_time(row.phi, row.restitution, row.re_t0_implied)
        assert t == pytest.approx(row.t_inf_paper, rel=1e-8)


def test_summary_names_each_column():
    text = table1_summary(table1_frame(table1_dataset()))
    assert "Re_T0 = 5: agrees" in text
    assert "Re_T0 = 10: differs" in text and "Re_T0 = 30: differs" in text


def test_dataset_records_parameters():
    ds = table1_dataset(k_form="sqrt_phi", rho_star=500.0)
    assert ds.attrs["k_form"] == "sqrt_phi" and ds.attrs["rho_star"] == 500.0
    assert ds["t_inf"].attrs["units"] == "d/sqrt(T0)"
    assert "version_numpy" in ds.attrs
    assert np.isnan(ds["t_inf_paper"].sel(phi=0.1, restitution=0.9, re_t0=5)) == (
        paper.table1_value(0.1, 0.9, 5) is None)
