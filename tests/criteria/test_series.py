"""Helpers of :mod:`hcsflow.criteria.series` that the study scripts share: runs grouped by size,
and each replicate's R1, R2 between outputs (closed-form values of linear series)."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from hcsflow.criteria.series import Series, mass_modes_at, runs_by_size


def _series(slope: float) -> Series:
    """R1 = 1 + slope t*, R2 = 2 at outputs t* 0, 10, 20."""
    t = np.array([0.0, 10.0, 20.0])
    mass = np.stack([1.0 + slope * t, np.full_like(t, 2.0), np.ones_like(t)], axis=1)
    return Series(t, mass, mass[:, :2], None)


def test_mass_modes_are_linear_between_outputs():
    r1, r2 = mass_modes_at([_series(0.1), _series(0.2)], 15.0)
    assert r1 == pytest.approx([2.5, 4.0]) and r2 == pytest.approx([2.0, 2.0])
    r1, _ = mass_modes_at([_series(0.1), _series(0.2)], np.array([5.0, 20.0]))
    assert r1.shape == (2, 2) and r1 == pytest.approx(np.array([[1.5, 3.0], [2.0, 5.0]]))


def test_runs_are_grouped_by_size_in_ascending_order():
    runs = [xr.Dataset(attrs={"box_length": size, "replicate": k})
            for k, size in enumerate([12, 8.0, 12.0, 8])]
    groups = runs_by_size(runs)
    assert list(groups) == [8.0, 12.0]
    assert [r.attrs["replicate"] for r in groups[12.0]] == [0, 2]
    assert [r.attrs["replicate"] for r in groups[8.0]] == [1, 3]
