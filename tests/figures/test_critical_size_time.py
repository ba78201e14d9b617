"""The L*_c(t*) figure from L*_c(t*) tables of known content."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from hcsflow.cli import main
from hcsflow.criteria import critical_size_time_table
from hcsflow.figures import critical_size_time_figure
from tests.test_criteria import T_GRID, linear_crossing, make_run


def _table(method: str, phi: float) -> pd.DataFrame:
    runs = [make_run(method, size, rep, phi=phi,
                     ratio_c=linear_crossing(T_GRID, 10.0 + 1500.0 / size / (1 + rep))
                     if rep < 3 else 0.4)
            for size in (10.0, 20.0, 30.0) for rep in range(4)]
    return critical_size_time_table(runs, t_end=200.0, with_fraction=True)


def test_a_panel_per_condition_and_both_rules(tmp_path):
    tables = [_table("cfd_dem", 0.1), _table("dns", 0.1), _table("cfd_dem", 0.2)]
    result = critical_size_time_figure(tables, [tmp_path / "f.png", tmp_path / "f.svg"])
    for path in result.images:
        assert path.stat().st_size > 5000
    panels = [ax for ax in result.figure.axes if ax.get_visible() and ax.lines]
    assert [ax.get_title() for ax in panels] == ["phi = 0.1, e = 0.9, Re_T0 = 5",
                                                 "phi = 0.2, e = 0.9, Re_T0 = 5"]
    gids = {ln.get_gid() for ln in panels[0].get_lines()}
    assert {"cfd_dem:fraction", "cfd_dem:mean", "dns:fraction", "dns:any"} <= gids
    # the paper's t* 200 marked
    assert any(np.all(np.asarray(ln.get_xdata()) == 200.0) for ln in panels[0].get_lines())
    fraction = next(ln for ln in panels[0].get_lines() if ln.get_gid() == "cfd_dem:fraction")
    rows = tables[0][tables[0]["replicate_rule"] == "fraction"]
    finite = np.asarray(fraction.get_ydata(), dtype=float)
    assert set(np.round(finite[np.isfinite(finite)], 9)) <= set(
        np.round(rows["critical_size"].dropna(), 9))
    assert "t* = 200" in result.caption and "bootstrap" in result.caption
    assert len(pd.read_csv(result.data)) == sum(len(t) for t in tables)


def test_command_line(tmp_path):
    path = tmp_path / "t.csv"
    _table("cfd_dem", 0.1).to_csv(path, index=False)
    assert main(["figure", "critical-size-time", "--tables", str(path), "--out",
                 str(tmp_path / "c.png")]) == 0
    assert (tmp_path / "c.csv").is_file()
    pd.DataFrame({"method": ["x"]}).to_csv(tmp_path / "bad.csv", index=False)
    assert main(["figure", "critical-size-time", "--tables", str(tmp_path / "bad.csv"),
                 "--out", str(tmp_path / "d.png")]) == 2


@pytest.mark.parametrize("suffix", [".txt"])
def test_bad_output_suffix(tmp_path, suffix):
    with pytest.raises(ValueError, match="suffix"):
        critical_size_time_figure([_table("cfd_dem", 0.1)], [tmp_path / f"x{suffix}"])
