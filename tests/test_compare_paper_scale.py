"""``scripts/compare_paper_scale.py``: two reductions side by side. Its null case (a reduction
against itself reads no change) and a change it must report, on the committed tables of the
10-replicate CFD-DEM Fig. 1 (``docs/paper-scale/cfd_dem_10_replicates/``)."""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "compare_paper_scale.py"
TABLES = ROOT / "docs" / "paper-scale" / "cfd_dem_10_replicates"
STUDY = "fig1_cfd_dem_phi03_e08"


@pytest.fixture(scope="module")
def compare():
    spec = importlib.util.spec_from_file_location("compare_paper_scale", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.compare


def test_a_reduction_against_itself_reads_no_change(compare):
    text = compare(TABLES, TABLES, ("a", "b"), [STUDY])
    # the README's numbers for this row: L*_c 14 in [12, 16], fraction rule 13.7 [12.7, 14.4]
    assert "paper rule: a 14 in [12, 16], b 14 in [12, 16]" in text
    assert "fraction rule: a 13.7 [12.7, 14.4], b 13.7 [12.7, 14.4]" in text
    rows = [line for line in text.splitlines() if line.startswith("| ") and "L*" not in line]
    assert len(rows) == 5 and all("| +0.00 |" in r for r in rows)
    assert "| 16 | 1.57 | 1.57 | +0.00 | unstable | unstable | 9 of 10 | 9 of 10 |" in text


def test_a_changed_size_is_reported(compare, tmp_path):
    other = tmp_path / "other"
    shutil.copytree(TABLES / "tables", other / "tables")
    path = other / "tables" / f"{STUDY}_stability.csv"
    table = pd.read_csv(path)
    at = table["box_length"] == 12.0
    table.loc[at, "ratio_c_max"] = 1.05
    table.loc[at, "state"] = "unstable"
    table.to_csv(path, index=False)
    text = compare(TABLES, other, ("a", "b"), [STUDY])
    assert "| 12 | 0.82 | 1.05 | +0.23 | stable | unstable |" in text
    assert compare(TABLES, tmp_path / "none", ("a", "b"), [STUDY]) == ""


def _flat_run(ratio: float):
    """A run file's spectra with R1/R2 = ``ratio`` at every output (R2 = 2)."""
    import numpy as np
    import xarray as xr

    t = np.linspace(0.0, 200.0, 41)
    mass = np.stack([np.full_like(t, 2.0 * ratio), np.full_like(t, 2.0), np.ones_like(t)], axis=1)
    return xr.Dataset({"R": (("t_star", "mode"), mass), "P": (("t_star", "mode"), mass)},
                      coords={"t_star": t, "mode": [1, 2, 3]})


def test_the_scatter_of_the_largest_mean_is_the_standard_error_of_a_mean():
    """Flat series: the largest mean is the mean of the replicates' ratios (R2 is the same in
    all), so its bootstrap standard error is the standard error of a mean, std/sqrt(n)
    (population std: the bootstrap's), within 5% at 2000 samples; identical replicates: 0."""
    import numpy as np

    spec = importlib.util.spec_from_file_location("compare_paper_scale", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    ratios = np.random.default_rng(3).normal(0.8, 0.2, 10)
    value, se = module.largest_mean_error([_flat_run(r) for r in ratios], 200.0)
    assert value == pytest.approx(ratios.mean(), rel=1e-12)
    assert se == pytest.approx(ratios.std() / np.sqrt(ratios.size), rel=0.05)
    assert module.largest_mean_error([_flat_run(0.5)] * 6, 200.0) == (pytest.approx(0.5), 0.0)
