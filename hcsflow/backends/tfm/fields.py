"""Initial fields of the KT-TFM, and the solids averages the diagnostics take of a field.

From the shared particle state of the (case, replicate) (:mod:`hcsflow.initial`), filtered onto
the grid with the Gaussian of :func:`hcsflow.backends.tfm.filter.filter_to_grid`
(:func:`fields_from_particles`): ``alpha.particles = phi_c``, ``U.particles = u_c`` and
``Theta.particles = (<|v|^2>_c - |u_c|^2)/3``, the temperature that the resolved velocity does
not carry (``<.>_c`` the same filter weights; non-negative by Cauchy-Schwarz), so that the
solids mass-weighted sum of ``3 Theta_c/2 + |u_c|^2/2`` equals the particles' kinetic energy.
``initial="uniform"`` gives ``alpha = phi``, ``U = 0``, ``Theta = T0`` (:func:`uniform_fields`):
the HCSt verification case. The gas starts at rest. :func:`load_initial_fields` picks one of
these from the ``initial`` argument of a run.

Fields are nondimensional (velocity in ``sqrt(T0)``, Theta in ``T0``), indexed ``[i, j, k]`` =
(x, y, z) cell. :func:`mean_theta` is the solids mass-weighted mean ``sum(alpha Theta)/
sum(alpha)`` and :func:`resolved_temperature` the resolved fluctuation energy ``sum(alpha
|U - U_m|^2)/(3 sum alpha)`` (equal cell volumes).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hcsflow.backends.tfm.settings import TfmSettings, n_cells_per_side
from hcsflow.case import RunCase
from hcsflow.units import sigma_to_fwhm


@dataclass
class InitialFields:
    """Nondimensional initial fields on the grid, indexed ``[i, j, k]`` = (x, y, z) cell:
    ``alpha`` (n, n, n), ``velocity`` (3, n, n, n) in ``sqrt(T0)``, ``theta`` (n, n, n) in
    ``T0``; ``kind`` says where they came from."""

    alpha: NDArray[np.float64]
    velocity: NDArray[np.float64]
    theta: NDArray[np.float64]
    kind: str
    attrs: dict[str, Any] = field(default_factory=dict)


def uniform_fields(phi: float, n_cells: int) -> InitialFields:
    """``alpha = phi``, ``U = 0``, ``Theta = T0 = 1``: the HCSt verification state."""
    shape = (n_cells, n_cells, n_cells)
    return InitialFields(np.full(shape, float(phi)), np.zeros((3, *shape)), np.ones(shape),
                         "uniform")


def fields_from_particles(positions: NDArray[np.float64], velocities: NDArray[np.float64],
                          box_length: float, n_cells: int, fwhm: float) -> InitialFields:
    """Filter a particle state (``d = 1``, ``T0 = 1`` units) onto the grid.

    ``alpha_c`` and ``u_c`` from :func:`hcsflow.backends.tfm.filter.filter_to_grid`; the sub-grid
    temperature ``Theta_c = (<|v|^2>_c - |u_c|^2)/3`` with ``<|v|^2>_c`` the same filter applied
    to the squared velocity components, so that the solids mass-weighted sum of
    ``3 Theta_c/2 + |u_c|^2/2`` equals the particles' kinetic energy.
    """
    from hcsflow.backends.tfm.filter import filter_to_grid

    pos = np.asarray(positions, dtype=np.float64)
    vel = np.asarray(velocities, dtype=np.float64)
    alpha, u = filter_to_grid(pos, vel, box_length, n_cells, fwhm)
    _, v2 = filter_to_grid(pos, vel**2, box_length, n_cells, fwhm)
    theta = (v2.sum(axis=0) - (u**2).sum(axis=0)) / 3.0
    theta = np.maximum(theta, 0.0)
    if not np.all(alpha > 0.0):
        raise ValueError(
            f"the filtered solids fraction has {int(np.sum(alpha <= 0))} empty cell(s); "
            f"use a wider filter (tfm.filter_width, here a FWHM of {fwhm:g} d) or coarser cells"
        )
    return InitialFields(alpha, u, theta, "particles",
                         {"n_particles": int(pos.shape[0]), "filter_fwhm": float(fwhm)})


def mean_theta(alpha: NDArray[np.float64], theta: NDArray[np.float64]) -> float:
    """Solids mass-weighted mean ``sum(alpha Theta)/sum(alpha)`` (equal cell volumes)."""
    return float(np.sum(alpha * theta) / np.sum(alpha))


def resolved_temperature(alpha: NDArray[np.float64], velocity: NDArray[np.float64]) -> float:
    """Resolved fluctuation energy ``sum(alpha |U - U_m|^2)/(3 sum(alpha))``, ``U_m`` the
    solids mass-weighted mean velocity (units of ``T0`` when ``U`` is in ``sqrt(T0)``)."""
    w = alpha / np.sum(alpha)
    mean_u = np.tensordot(velocity, w, axes=3)
    dev = velocity - mean_u[:, None, None, None]
    return float(np.sum(w * np.sum(dev**2, axis=0)) / 3.0)


def filter_fwhm(settings: TfmSettings) -> float:
    """FWHM in d of the initial filter: ``tfm.filter_width`` itself (``filter_width_meaning =
    "fwhm"``) or ``2 sqrt(2 ln 2) filter_width`` (``"sigma"``; the settings allow no other)."""
    width = float(settings.filter_width)
    return width if settings.filter_width_meaning == "fwhm" else sigma_to_fwhm(width)


def load_initial_fields(initial: str | os.PathLike[str], case: RunCase, settings: TfmSettings
                        ) -> InitialFields:
    """``"uniform"``, or a path to an initial-state file of :mod:`hcsflow.initial`, or
    ``"particles"`` (the shared state of ``(phi, box_length, seed, replicate)``, generated);
    :func:`hcsflow.initial.load_state` checks a file against the case."""
    n = n_cells_per_side(case.box_length, settings.cell_size)
    if str(initial) == "uniform":
        return uniform_fields(case.phi, n)
    from hcsflow.initial import load_state

    pos, vel, _ = load_state(case.phi, case.box_length, case.seed, case.replicate,
                             None if str(initial) == "particles" else initial)
    fields = fields_from_particles(pos, vel, case.box_length, n, filter_fwhm(settings))
    fields.attrs["initial_seed"] = int(case.seed)
    return fields
