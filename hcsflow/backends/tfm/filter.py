"""Gaussian filter of a particle state onto a periodic grid (the KT-TFM's initial fields).

The continuum model starts from the shared particle state (:mod:`hcsflow.initial`) filtered onto
its periodic grid with a Gaussian of full width at half maximum ``fwhm`` (4 d by default; our
reading of the paper's "width of four particle diameters"), conserving total solids volume and
momentum to round-off (:func:`filter_to_grid`, :func:`filter_dataset`). With cells of side
``h = L/n`` (centres ``(i + 1/2) h``, units ``d``) and particle volume ``V_p = pi/6``::

    phi[i, j, k] = (V_p / h^3) sum_p wx_p[i] wy_p[j] wz_p[k]
    u[:, i, j, k] = (V_p / h^3) sum_p wx_p[i] wy_p[j] wz_p[k] v_p / phi[i, j, k]

where ``w*_p`` are periodic 1D Gaussian weights ``exp(-r^2/(2 sigma^2))`` of the distance ``r``
from the particle to the cell centre, cut off at ``|r| <= truncate * sigma`` and normalised to
sum to 1 per particle, ``sigma = fwhm / (2 sqrt(2 ln 2))``
(:func:`hcsflow.units.fwhm_to_sigma`). The deposit is a compiled (numba) sequential loop; this
module is imported only when a filter is needed, so that importing the backend stays light.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numba
import numpy as np
import xarray as xr
from numpy.typing import ArrayLike, NDArray

from hcsflow.initial import XYZ, add_extra_attrs
from hcsflow.placement import PARTICLE_VOLUME, check_box_length, check_positive_float
from hcsflow.units import fwhm_to_sigma

DEFAULT_FWHM = 4.0
"""Default full width at half maximum of the Gaussian filter, in units of ``d``."""

DEFAULT_TRUNCATE = 6.0
"""Default cut-off radius of the Gaussian filter, in standard deviations (``exp(-18)`` tail)."""


@numba.njit(cache=True)
def _weights_1d(
    x: float,
    cell: float,
    n: int,
    sigma: float,
    radius: float,
    half: int,
    idx: NDArray[np.int64],
    w: NDArray[np.float64],
) -> int:
    """Normalised periodic 1D Gaussian weights of a particle at ``x`` on ``n`` cells of side h.

    ``w_i = g((i + 1/2) h - x) / sum_j g(...)`` (``h = cell``) with
    ``g(r) = exp(-r^2/(2 sigma^2))`` for ``|r| <= radius`` and 0 beyond, summed over periodic
    images. Fills ``idx``/``w`` and returns how many entries are used (all ``n`` cells when
    the window wraps the box).
    """
    c = int(math.floor(x / cell))
    if c >= n:
        c = n - 1
    if c < 0:
        c = 0
    width = 2 * half + 1
    inv = 0.5 / (sigma * sigma)
    total = 0.0
    if width <= n:
        count = width
        for m in range(width):
            off = c + m - half
            r = (off + 0.5) * cell - x
            val = math.exp(-r * r * inv) if abs(r) <= radius else 0.0
            idx[m] = ((off % n) + n) % n
            w[m] = val
            total += val
    else:
        count = n
        for i in range(n):
            idx[i] = i
            w[i] = 0.0
        for m in range(width):
            off = c + m - half
            r = (off + 0.5) * cell - x
            if abs(r) <= radius:
                val = math.exp(-r * r * inv)
                w[((off % n) + n) % n] += val
                total += val
    for i in range(count):
        w[i] /= total
    return count


@numba.njit(cache=True)
def _deposit(
    positions: NDArray[np.float64],
    velocities: NDArray[np.float64],
    box_length: float,
    n: int,
    sigma: float,
    radius: float,
    half: int,
    acc: NDArray[np.float64],
) -> None:
    """Add each particle's ``(pi/6)/V_cell * w_x w_y w_z * (1, v_x, v_y, v_z)`` to ``acc``.

    ``acc`` has shape ``(n, n, n, 4)``: solids fraction and the three solids-momentum
    components side by side, so the innermost loop writes contiguous memory.
    """
    cell = box_length / n
    vol_ratio = (math.pi / 6.0) / (cell * cell * cell)
    size = max(2 * half + 1, n)
    ix = np.empty(size, np.int64)
    iy = np.empty(size, np.int64)
    iz = np.empty(size, np.int64)
    wx = np.empty(size, np.float64)
    wy = np.empty(size, np.float64)
    wz = np.empty(size, np.float64)
    for p in range(positions.shape[0]):
        kx = _weights_1d(positions[p, 0], cell, n, sigma, radius, half, ix, wx)
        ky = _weights_1d(positions[p, 1], cell, n, sigma, radius, half, iy, wy)
        kz = _weights_1d(positions[p, 2], cell, n, sigma, radius, half, iz, wz)
        vx = velocities[p, 0]
        vy = velocities[p, 1]
        vz = velocities[p, 2]
        for a in range(kx):
            i = ix[a]
            wa = vol_ratio * wx[a]
            for b in range(ky):
                j = iy[b]
                wab = wa * wy[b]
                for c in range(kz):
                    k = iz[c]
                    wt = wab * wz[c]
                    acc[i, j, k, 0] += wt
                    acc[i, j, k, 1] += wt * vx
                    acc[i, j, k, 2] += wt * vy
                    acc[i, j, k, 3] += wt * vz


def _particle_array(name: str, value: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] < 1:
        raise ValueError(f"{name} has shape {arr.shape}; expected (N, 3) with N >= 1")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains non-finite values")
    return np.ascontiguousarray(arr)


def filter_to_grid(
    positions: ArrayLike,
    velocities: ArrayLike,
    box_length: float,
    n_cells: int,
    fwhm: float = DEFAULT_FWHM,
    *,
    truncate: float = DEFAULT_TRUNCATE,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Gaussian-filter particles onto a periodic ``n^3`` grid: solids fraction and velocity.

    With cells of side ``h = L/n`` (centres ``(i + 1/2) h``, units ``d``) and particle volume
    ``V_p = pi/6``::

        phi[i, j, k] = (V_p / h^3) sum_p wx_p[i] wy_p[j] wz_p[k]
        u[:, i, j, k] = (V_p / h^3) sum_p wx_p[i] wy_p[j] wz_p[k] v_p / phi[i, j, k]

    where ``w*_p`` are periodic 1D Gaussian weights ``exp(-r^2/(2 sigma^2))`` of the distance
    ``r`` from the particle to the cell centre, cut off at ``|r| <= truncate * sigma`` and
    normalised to sum to 1 per particle, ``sigma = fwhm / (2 sqrt(2 ln 2))``. Hence
    ``sum(phi) h^3 = N pi/6`` and ``sum(phi u) h^3 = (pi/6) sum_p v_p`` to round-off.

    Parameters
    ----------
    positions, velocities
        ``(N, 3)`` arrays (units ``d`` and ``sqrt(T0)``); positions are wrapped into
        ``[0, L)``.
    box_length
        Side ``L`` of the periodic cube (units ``d``), > 0.
    n_cells
        Cells per side ``n >= 1``.
    fwhm
        Full width at half maximum of the Gaussian (units ``d``), > 0.
    truncate
        Cut-off radius in standard deviations, > 0.

    Returns
    -------
    phi_field, u_field
        ``phi_field`` shape ``(n, n, n)`` indexed ``[i, j, k]`` = (x, y, z) cell;
        ``u_field`` shape ``(3, n, n, n)``, 0 where ``phi_field`` is 0.
    """
    pos = _particle_array("positions", positions)
    vel = _particle_array("velocities", velocities)
    if vel.shape != pos.shape:
        raise ValueError(
            f"velocities has shape {vel.shape}; expected the shape of positions {pos.shape}"
        )
    box_length = check_box_length(box_length, minimum=0.0)
    if isinstance(n_cells, bool) or not isinstance(n_cells, numbers.Integral) or n_cells < 1:
        raise ValueError(f"n_cells = {n_cells!r} is out of range: must be an integer >= 1")
    n = int(n_cells)
    fwhm = check_positive_float("fwhm", fwhm)
    truncate = check_positive_float("truncate", truncate)
    sigma = fwhm_to_sigma(fwhm)
    radius = truncate * sigma
    cell = box_length / n
    half = math.ceil(radius / cell + 0.5)
    pos = np.mod(pos, box_length)
    acc = np.zeros((n, n, n, 4), dtype=np.float64)
    _deposit(pos, vel, box_length, n, sigma, radius, half, acc)
    phi_field = np.ascontiguousarray(acc[..., 0])
    mom = np.ascontiguousarray(np.moveaxis(acc[..., 1:], -1, 0))
    del acc
    u_field = np.zeros_like(mom)
    occupied = phi_field > 0.0
    u_field[:, occupied] = mom[:, occupied] / phi_field[occupied]
    return phi_field, u_field


def filter_dataset(
    positions: ArrayLike,
    velocities: ArrayLike,
    box_length: float,
    n_cells: int,
    fwhm: float = DEFAULT_FWHM,
    *,
    truncate: float = DEFAULT_TRUNCATE,
    **extra_attrs: Any,
) -> xr.Dataset:
    """:func:`filter_to_grid` as a Dataset: ``phi`` (x, y, z) and ``u_s`` (component, x, y, z).

    Coordinates ``x``, ``y``, ``z`` are the cell centres ``(i + 1/2) L/n`` (units ``d``),
    ``component`` is ``"x", "y", "z"``. Attributes: ``fwhm``, ``sigma``, ``truncate``,
    ``n_cells``, ``cell_size``, ``box_length``, ``n_particles``, ``particle_volume``,
    ``kernel`` (a description), software versions and ``extra_attrs`` (flattened by
    :func:`hcsflow.provenance.netcdf_attrs`; they must not reuse these names).
    """
    phi_field, u_field = filter_to_grid(
        positions, velocities, box_length, n_cells, fwhm, truncate=truncate
    )
    n = phi_field.shape[0]
    box_length = float(box_length)
    cell = box_length / n
    centres = (np.arange(n, dtype=np.float64) + 0.5) * cell
    sigma = fwhm_to_sigma(float(fwhm))
    attrs: dict[str, Any] = {
        "title": "hcsflow Gaussian-filtered initial solids fields",
        "fwhm": float(fwhm),
        "sigma": sigma,
        "truncate": float(truncate),
        "n_cells": n,
        "cell_size": cell,
        "box_length": box_length,
        "n_particles": int(np.shape(positions)[0]),
        "particle_volume": PARTICLE_VOLUME,
        "kernel": (
            "periodic Gaussian exp(-r^2/(2 sigma^2)), sigma = fwhm/(2 sqrt(2 ln 2)), separable, "
            "sampled at cell centres, cut off at |r| <= truncate*sigma per axis, 1D weights "
            "normalised to sum 1 per particle (conserves solids volume and momentum)"
        ),
    }
    add_extra_attrs(attrs, extra_attrs, "filter")
    axis = {"units": "d", "long_name": "cell centre"}
    return xr.Dataset(
        data_vars={
            "phi": (
                ("x", "y", "z"),
                phi_field,
                {"long_name": "filtered solids volume fraction", "units": "1"},
            ),
            "u_s": (
                ("component", "x", "y", "z"),
                u_field,
                {"long_name": "filtered solids velocity", "units": "sqrt(T0)"},
            ),
        },
        coords={
            "component": ("component", np.array(XYZ), {"long_name": "velocity component"}),
            "x": ("x", centres, axis),
            "y": ("y", centres.copy(), axis),
            "z": ("z", centres.copy(), axis),
        },
        attrs=attrs,
    )
