"""Parameters of a CFD-DEM run: the physical case and the numerical settings.

Kept free of heavy imports, so that the command line can take its defaults from here.
"""

from __future__ import annotations

from dataclasses import dataclass

from hcsflow.case import RunCase


@dataclass
class CFDDEMSettings:
    """Numerical settings of a CFD-DEM run (the config's ``cfd_dem`` section)."""

    dem_substeps: int = 20
    cell_size: float = 2.0
    skin: float = 0.25
    drift_interval: float = 1.0
    output_interval: float = 0.5
    snapshot_interval: float = 0.0
    checkpoint_minutes: float = 5.0
    gas_advection: bool = True
    phi_max: float = 0.64
    coll_fraction: float = 10.0
    thermal_drag: str = "none"
    k_form: str = "mfix_exa"
    eps_m: float = 0.01


@dataclass(frozen=True)
class CFDDEMCase(RunCase):
    """The physical case of :class:`hcsflow.case.RunCase`, plus ``granular`` (no gas:
    ``rho* -> infinity``, for Haff's law)."""

    granular: bool = False

