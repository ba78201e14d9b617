"""Tests of the KT-TFM's Gaussian filter of a particle state onto the grid."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

from hcsflow.backends.tfm.filter import filter_dataset, filter_to_grid
from hcsflow.placement import random_state
from hcsflow.units import fwhm_to_sigma

V_P = math.pi / 6.0

# (phi, box_length): dilute, non-integer box, the paper's densest phi, a tiny box (2 cells per
# side in the cell list) and a dense case near the practical RSA limit
CASES = [(0.05, 6.0), (0.2, 7.3), (0.3, 10.0), (0.3, 2.5), (0.35, 12.0)]


@pytest.fixture(scope="module", params=CASES, ids=[f"phi{p}-L{L}" for p, L in CASES])
def state(request):
    phi, box_length = request.param
    positions, velocities = random_state(phi, box_length, seed=12345)
    return phi, box_length, positions, velocities


@pytest.mark.parametrize("n_cells", [3, 6, 12], ids=lambda n: f"n{n}")
def test_filter_conserves_volume_and_momentum(state, n_cells):
    _, box_length, positions, velocities = state
    # a drift makes the total momentum nonzero, so a relative tolerance is meaningful
    drifting = velocities + np.array([1.0, -0.5, 0.25])
    phi_field, u_field = filter_to_grid(positions, drifting, box_length, n_cells)
    cell_volume = (box_length / n_cells) ** 3
    assert phi_field.shape == (n_cells,) * 3 and u_field.shape == (3,) + (n_cells,) * 3
    # round-off of a sum of N (2M+1)^3 positive products: ~1e-15 relative; 1e-12 as specified
    np.testing.assert_allclose(phi_field.sum() * cell_volume, positions.shape[0] * V_P,
                               rtol=1e-12)
    np.testing.assert_allclose((phi_field * u_field).sum(axis=(1, 2, 3)) * cell_volume,
                               V_P * drifting.sum(axis=0), rtol=1e-12)


@pytest.mark.parametrize(
    "spacing, count, offset",
    [(1.0, 8, (0.3, 0.6, 0.1)), (1.0, 3, (0.2, 0.2, 0.7)), (2.0, 5, (0.0, 0.5, 0.9))],
)
def test_simple_cubic_lattice_filters_to_uniform_field(spacing, count, offset):
    # one particle per cell at the same place in every cell: by the discrete translation
    # symmetry every cell receives sum_m w(m) = 1 per axis, so phi = (pi/6)/h^3 exactly
    box_length = spacing * count
    axis = (np.arange(count)[:, None] + np.array(offset)) * spacing
    grid = np.meshgrid(axis[:, 0], axis[:, 1], axis[:, 2], indexing="ij")
    positions = np.stack(grid, axis=-1).reshape(-1, 3)
    v0 = np.array([0.3, -1.2, 0.7])
    velocities = np.tile(v0, (positions.shape[0], 1))
    phi_field, u_field = filter_to_grid(positions, velocities, box_length, count)
    # only round-off of the weight sums (~1e-15) separates the cells; 1e-12 as specified
    np.testing.assert_allclose(phi_field, V_P / spacing**3, rtol=1e-12, atol=0)
    np.testing.assert_allclose(u_field, np.broadcast_to(v0[:, None, None, None], u_field.shape),
                               rtol=1e-12, atol=1e-12)


def test_filter_width_is_fwhm():
    # one particle at a cell centre, cells of side 1: the cells 2 = fwhm/2 away hold exactly
    # half the peak value (g(fwhm/2) = 1/2 by definition of the FWHM), up to round-off
    positions = np.array([[20.5, 20.5, 20.5]])
    phi_field, _ = filter_to_grid(positions, np.zeros((1, 3)), 40.0, 40, fwhm=4.0)
    peak = phi_field[20, 20, 20]
    for cell in [(22, 20, 20), (18, 20, 20), (20, 22, 20), (20, 20, 18)]:
        assert phi_field[cell] / peak == pytest.approx(0.5, rel=1e-12)


def test_filter_variance_is_sigma_squared():
    # the marginal profile of one particle has variance sigma^2 = (fwhm/(2 sqrt(2 ln 2)))^2;
    # with truncate = 10 the cut tail is ~1e-20 and the lattice-sampling error of the second
    # moment is ~exp(-2 pi^2 sigma^2/h^2) ~ 1e-25, so 1e-12 is round-off
    x0 = 15.3
    positions = np.array([[x0, 7.0, 3.0]])
    phi_field, _ = filter_to_grid(positions, np.zeros((1, 3)), 30.0, 30, fwhm=4.0, truncate=10.0)
    profile = phi_field.sum(axis=(1, 2))
    x = np.arange(30) + 0.5 - x0
    mean = np.sum(profile * x) / profile.sum()
    variance = np.sum(profile * (x - mean) ** 2) / profile.sum()
    assert mean == pytest.approx(0.0, abs=1e-12)
    assert variance == pytest.approx(fwhm_to_sigma(4.0) ** 2, rel=1e-12)
    assert fwhm_to_sigma(4.0) == pytest.approx(4.0 / 2.3548200450309493, rel=1e-15)


def test_filter_is_periodic():
    # shifting every particle by one cell (wrapping through the boundary) rolls the field by
    # one cell; only round-off of the shifted positions (~1e-15) differs
    box_length, n_cells = 8.0, 8
    positions, velocities = random_state(0.2, box_length, seed=4)
    phi_a, u_a = filter_to_grid(positions, velocities, box_length, n_cells)
    shifted = np.mod(positions + np.array([1.0, 0.0, 0.0]), box_length)
    phi_b, u_b = filter_to_grid(shifted, velocities, box_length, n_cells)
    np.testing.assert_allclose(phi_b, np.roll(phi_a, 1, axis=0), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(u_b, np.roll(u_a, 1, axis=1), rtol=1e-10, atol=1e-12)


def test_filter_velocity_zero_where_empty():
    # a narrow kernel (fwhm 1, cut at 6 sigma = 2.5 d) leaves most of a 20^3 grid empty
    positions = np.array([[3.2, 4.1, 5.7]])
    phi_field, u_field = filter_to_grid(positions, np.array([[1.0, 2.0, 3.0]]), 20.0, 20,
                                        fwhm=1.0)
    empty = phi_field == 0.0
    assert empty.sum() > 0.9 * empty.size
    assert np.all(u_field[:, empty] == 0.0)
    np.testing.assert_allclose(u_field[:, ~empty], np.array([[1.0], [2.0], [3.0]])
                               * np.ones((1, (~empty).sum())), rtol=1e-14)


@pytest.mark.parametrize(
    "positions, velocities, box_length, n_cells, kwargs, word",
    [
        (np.zeros((4, 2)), np.zeros((4, 2)), 5.0, 4, {}, "positions"),
        (np.zeros((4, 3)), np.zeros((3, 3)), 5.0, 4, {}, "velocities"),
        (np.zeros((0, 3)), np.zeros((0, 3)), 5.0, 4, {}, "positions"),
        (np.full((4, 3), np.nan), np.zeros((4, 3)), 5.0, 4, {}, "positions"),
        (np.zeros((4, 3)), np.zeros((4, 3)), 0.0, 4, {}, "box_length"),
        (np.zeros((4, 3)), np.zeros((4, 3)), 5.0, 0, {}, "n_cells"),
        (np.zeros((4, 3)), np.zeros((4, 3)), 5.0, 2.5, {}, "n_cells"),
        (np.zeros((4, 3)), np.zeros((4, 3)), 5.0, 4, {"fwhm": -1.0}, "fwhm"),
        (np.zeros((4, 3)), np.zeros((4, 3)), 5.0, 4, {"truncate": 0.0}, "truncate"),
    ],
)
def test_filter_rejects_bad_arguments(positions, velocities, box_length, n_cells, kwargs, word):
    with pytest.raises(ValueError, match=word):
        filter_to_grid(positions, velocities, box_length, n_cells, **kwargs)


def test_filter_dataset():
    positions, velocities = random_state(0.3, 6.0, seed=1)
    ds = filter_dataset(positions, velocities, 6.0, 4, fwhm=3.0, case="c1")
    phi_field, u_field = filter_to_grid(positions, velocities, 6.0, 4, fwhm=3.0)
    assert isinstance(ds, xr.Dataset)
    assert ds["phi"].dims == ("x", "y", "z")
    assert ds["u_s"].dims == ("component", "x", "y", "z")
    np.testing.assert_array_equal(ds["phi"].values, phi_field)
    np.testing.assert_array_equal(ds["u_s"].values, u_field)
    np.testing.assert_array_equal(ds["x"].values, [0.75, 2.25, 3.75, 5.25])
    assert list(ds["component"].values) == ["x", "y", "z"]
    assert ds["phi"].attrs["units"] == "1" and ds["u_s"].attrs["units"] == "sqrt(T0)"
    assert ds["x"].attrs["units"] == "d"
    assert ds.attrs["fwhm"] == 3.0 and ds.attrs["n_cells"] == 4
    assert ds.attrs["box_length"] == 6.0 and ds.attrs["case"] == "c1"
    assert ds.attrs["sigma"] == pytest.approx(fwhm_to_sigma(3.0), rel=1e-15)
    assert "Gaussian" in ds.attrs["kernel"]
