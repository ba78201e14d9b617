"""L*_c(t*) and the onset tables (hcsflow.criteria.time_dependence): every row is what the
criterion gives with t_end at that time; null states read F = 0 at every t*."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from hcsflow.criteria import assess, critical_size_time, critical_size_time_table, onset_tables
from tests.test_criteria import T_GRID, _spectra_run, linear_crossing, make_run

SIZES = (10.0, 20.0, 30.0, 40.0)


def _particle_runs(method: str) -> list[xr.Dataset]:
    """5 replicates per size; at L* 10, 20, 30, 40 that many of them cross R1/R2 = 1 (at
    t* 60, 80, 100, ...): 0, 1, 3 and 4."""
    runs = []
    for size, n_cross in zip(SIZES, (0, 1, 3, 4), strict=True):
        for rep in range(5):
            ratio = linear_crossing(T_GRID, 60.0 + 20.0 * rep) if rep < n_cross else 0.5
            runs.append(make_run(method, size, rep, ratio_c=ratio))
    return runs


def _tfm_runs() -> list[xr.Dataset]:
    """dphi_max decays to a minimum at t* 50 + 30 j, then rises, for sizes 20 and 40 (j the
    replicate), stays flat below 1% at 10, decays for ever at 30."""
    runs = []
    for size in SIZES:
        for rep in range(2):
            t_min = 50.0 + 30.0 * rep
            if size in (20.0, 40.0):
                dphi = 0.02 + 1e-6 * (T_GRID - t_min) ** 2
            elif size == 30.0:
                dphi = 0.05 * np.exp(-T_GRID / 50.0) + 0.011
            else:
                dphi = np.full(T_GRID.size, 0.005)
            runs.append(make_run("tfm", size, rep, dphi=dphi))
    return runs


CASES = {"dns": _particle_runs, "cfd_dem": _particle_runs, "tfm": lambda _m: _tfm_runs()}


@pytest.mark.parametrize("method", list(CASES))
@pytest.mark.parametrize("rule", [None, "any", "mean", "fraction"])
def test_every_row_is_the_criterion_at_that_time(method: str, rule: str | None) -> None:
    runs = CASES[method](method)
    options = {} if rule is None else {"replicate_rule": rule}
    if method == "tfm" and rule is not None:
        options["time_rule"] = None
    options = {k: v for k, v in options.items() if v is not None}
    table = critical_size_time(runs, t_end=200.0, **options)
    assert table["t_star"].iloc[0] == 0.0 and table["t_star"].iloc[-1] == 200.0
    assert table["t_star"].is_monotonic_increasing
    # the initial state is never an onset: every size stable at the first output
    assert table["status"].iloc[0] == "all_stable"
    for t in (1.0, 30.0, 59.0, 60.0, 75.5, 100.0, 140.0, 200.0):
        summary = assess(runs, t_end=t, **options).summary
        row = table[table["t_star"] <= t].iloc[-1]
        for mine, theirs in (("critical_size", "L_c"), ("lower", "L_c_lower"),
                             ("upper", "L_c_upper")):
            a, b = float(row[mine]), float(summary[theirs])
            assert (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, rel=1e-12), (t, mine)
        assert row["status"] == summary["status"], t


def test_paper_rule_and_fraction_rule_side_by_side() -> None:
    table = critical_size_time_table(_particle_runs("cfd_dem"), t_end=200.0, with_fraction=True)
    assert set(table["replicate_rule"]) == {"mean", "fraction"}
    assert {"method", "phi", "t_star", "critical_size", "lower", "upper", "confidence",
            "bootstrap_seed"} <= set(table.columns)
    late = table[table["replicate_rule"] == "fraction"].iloc[-1]
    # by t* 200: F = 0, 0.2, 0.6, 0.8: L*_c = 20 + (0.5 - 0.2)/(0.6 - 0.2) * 10 = 27.5
    assert late["critical_size"] == pytest.approx(27.5, rel=1e-12)
    assert late["lower"] <= 27.5 <= late["upper"]


def test_null_states_read_no_fraction_clustered(null_states: list[dict]) -> None:
    """150 runs frozen in random initial states (phi 0.1-0.3, L* 6-40), and a homogeneous state
    seen at 20 times as 20 independent random states: F = 0 at every t*, and the fraction rule
    finds every size stable at every t*."""
    t = np.array([0.0, 5.0, 10.0])
    frozen = [_spectra_run("cfd_dem", [s["spectra"]] * 3, t, s["phi"], s["box_length"], 0)
              for s in null_states]
    onsets, fractions = onset_tables(frozen, t_end=10.0)
    assert not onsets["observed"].any()
    assert (fractions["fraction"] == 0.0).all()
    table = critical_size_time_table(frozen, t_end=10.0, replicate_rule="fraction")
    assert set(table["status"]) == {"all_stable"}


def test_uniform_tfm_run_reads_no_onset(tmp_path: Path) -> None:
    """A real KT-TFM run from the uniform HCSt (no particles, no perturbation): dphi_max stays
    below its threshold, so no replicate has an onset and F = 0 throughout."""
    from hcsflow.backends import BACKENDS
    from hcsflow.case import RunCase
    from hcsflow.output import read_run

    backend = BACKENDS["tfm"]
    out = tmp_path / "uniform.nc"
    backend.run(RunCase(0.2, 0.9, 5.0, 8.0, 15.0), backend.settings_type(), "uniform", out)
    run = read_run(out)
    onsets, fractions = onset_tables([run], t_end=15.0)
    assert not onsets["observed"].any()
    assert (fractions["fraction"] == 0.0).all()
    assert critical_size_time([run], t_end=15.0, replicate_rule="fraction",
                              time_rule=None)["status"].eq("all_stable").all()


def test_onset_tables_keep_censored_replicates() -> None:
    runs = _particle_runs("dns")
    onsets, fractions = onset_tables(runs, t_end=200.0)
    assert len(onsets) == len(runs) * 3  # t_c, t_vv, t_c23 (no dphi_max in these runs)
    clustering = onsets[onsets["event"] == "t_c"]
    assert clustering["criterion_event"].all()
    assert clustering["observed"].sum() == 0 + 1 + 3 + 4
    assert (clustering.loc[~clustering["observed"], "censored_at"] == 300.0).all()
    assert clustering.loc[~clustering["observed"], "onset"].isna().all()
    km = fractions[(fractions["event"] == "t_c") & (fractions["box_length"] == 30.0)]
    assert km["fraction"].iloc[-1] == pytest.approx(0.6, rel=1e-14)
    assert km["events"].sum() == 3 and km["censored"].sum() == 2


def test_unstable_case_reads_fraction_one() -> None:
    """Every replicate crosses R1/R2 = 1 at t* 50: F jumps from 0 to 1 there at every size."""
    runs = [make_run("cfd_dem", size, rep, ratio_c=linear_crossing(T_GRID, 50.0))
            for size in (8.0, 16.0) for rep in range(3)]
    _, fractions = onset_tables(runs, t_end=200.0)
    km = fractions[fractions["event"] == "t_c"]
    assert set(km.loc[km["t_star"] >= 50.0, "fraction"]) == {1.0}
    assert set(km.loc[km["t_star"] < 50.0, "fraction"]) == {0.0}
    table = critical_size_time(runs, t_end=200.0, replicate_rule="fraction")
    assert table.loc[table["t_star"] >= 50.0, "status"].eq("all_unstable").all()
    assert table.loc[table["t_star"] < 50.0, "status"].eq("all_stable").all()


def test_table_is_a_step_function_of_few_rows() -> None:
    table = critical_size_time(_particle_runs("cfd_dem"), t_end=200.0, replicate_rule="any")
    assert len(table) < 10 < T_GRID.size
    assert isinstance(table, pd.DataFrame)


def test_tfm_onset_is_the_growth_after_the_minimum_not_the_first_transient() -> None:
    """As measured at phi 0.3, L* 12 and 16: dphi_max rises for a moment after the filtered
    start (0.12 -> 0.13 by t* 0.5), decays to a minimum above 1% near t* 13, then grows. The
    onset needs the whole slope window, so it is in the growth (after t* 13), not at t* 0.5."""
    t = np.arange(0.0, 200.5, 0.5)
    dphi = 0.04 + 0.09 * np.exp(-t / 5.0) * (1.0 + 0.8 * t * np.exp(-t)) + 2e-4 * np.clip(
        t - 13.0, 0.0, None) ** 1.5
    assert dphi[1] > dphi[0]  # the transient rise
    run = make_run("tfm", 12.0, 0, t=t, dphi=dphi)
    onsets, _ = onset_tables([run], t_end=200.0)
    found = onsets[onsets["event"] == "t_dphi"].iloc[0]
    assert found["observed"] and 13.0 < found["onset"] < 30.0
