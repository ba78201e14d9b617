"""The settings study's paired grid comparison (``scripts/study_cfd_dem_settings.py``): its null
case (the same runs on both sides must read no change) and a change it must see."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

SCRIPT = Path(__file__).resolve().parents[3] / "scripts" / "study_cfd_dem_settings.py"


@pytest.fixture(scope="module")
def study():
    spec = importlib.util.spec_from_file_location("study_cfd_dem_settings", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _run(replicate: int, r1_scale: float = 1.0) -> xr.Dataset:
    """A run file's spectra: R1/R2 rising from 0.3 + 0.05 k, different for every replicate."""
    t = np.linspace(0.0, 500.0, 101)
    r2 = np.full_like(t, 2.0)
    r1 = (0.3 + 0.05 * replicate + 0.001 * t) * r2 * r1_scale
    mass = np.stack([r1, r2, np.ones_like(t)], axis=1)
    return xr.Dataset({"R": (("t_star", "mode"), mass), "P": (("t_star", "mode"), mass)},
                      coords={"t_star": t, "mode": [1, 2, 3]}, attrs={"replicate": replicate})


def _cells(row: str) -> list[str]:
    return [c.strip() for c in row.strip("|").split("|")]


def test_the_same_runs_on_both_sides_read_no_change(study):
    runs = [_run(k) for k in range(6)]
    cells = _cells(study.paired_row(runs, list(reversed(runs)), "null"))
    assert cells[1] == "6"
    assert cells[2].split(" / ") == ["+0.00 [+0.00, +0.00]"] * 3


def test_a_change_in_every_replicate_is_seen_with_its_size(study):
    """R1 1.4 times larger in every replicate: the ratio of the means grows by 0.4 of the
    first setting's (at t* 200: the mean of 0.3 + 0.05 k + 0.2 over k = 0-5 is 0.625, so
    +0.25), and the paired interval excludes 0."""
    a = [_run(k) for k in range(6)]
    b = [_run(k, r1_scale=1.4) for k in (5, 3, 1, 0, 2, 4)]  # matched by replicate, not order
    at_200 = _cells(study.paired_row(a, b, "moved"))[2].split(" / ")[0]
    diff, interval = at_200.split(" ", 1)
    lo, hi = (float(x) for x in interval.strip("[]").split(","))
    assert float(diff) == pytest.approx(0.25, abs=0.005)
    assert 0.0 < lo <= float(diff) <= hi


def _sized(replicate: int, box_length: float, r1_scale: float = 1.0) -> xr.Dataset:
    run = _run(replicate, r1_scale)
    run.attrs["box_length"] = box_length
    return run


def test_pairs_by_size_read_the_null_case_and_a_change(study):
    """Two sizes, 6 replicates each. Against itself: no change, no crossings (the largest
    replicate reads 0.75 at t* 200). With R1 1.4 times larger at L* 12 only: +0.25 there (as
    above), and one replicate (k = 5: 1.4 (0.55 + 0.001 t) reaches 1 at t* 164) crosses by
    t* 200, where k = 4 crosses only at t* 214."""
    a = [_sized(k, size) for size in (8.0, 12.0) for k in range(6)]
    null = study.paired_sizes(a, a, ("a", "a")).splitlines()
    assert len(null) == 4
    for line in null[2:]:
        cells = _cells(line)
        assert cells[1] == cells[2] and cells[3] == "+0.00 [+0.00, +0.00]"
        assert cells[4] == cells[5] == "0 of 6"
    b = [_sized(k, 8.0) for k in range(6)] + [_sized(k, 12.0, 1.4) for k in range(6)]
    rows = {float(_cells(line)[0]): _cells(line) for line in
            study.paired_sizes(a, b, ("a", "b")).splitlines()[2:]}
    assert rows[8.0][3] == "+0.00 [+0.00, +0.00]"
    assert float(rows[12.0][3].split()[0]) == pytest.approx(0.25, abs=0.005)
    assert rows[12.0][4] == "0 of 6" and rows[12.0][5] == "1 of 6"
