"""Parameters of a CFD-DEM run: the physical case and the numerical settings.

Kept free of heavy imports, so that the command line can take its defaults from here.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from hcsflow.case import RunCase
from hcsflow.config import ConfigError

#: Largest coupling step allowed, as a fraction of a particle's drag relaxation time.
MAX_DRAG_STEP = 0.2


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


def drag_step(phi: float, restitution: float, re_t0: float, rho_star: float,
              settings: CFDDEMSettings | dict[str, Any]) -> float:
    """``dt_cfd/tau_p``: the coupling step over a particle's drag relaxation time.

    ``tau_p = m/gamma`` with ``m = pi/6`` and ``gamma = 3 pi mu_f R`` at the mean solids
    fraction, ``mu_f = 1/(rho* Re_T0)``, ``R = (1-phi) F(phi, 0)`` (Beetstra) or, with the
    thermal drag, ``max(R, R_diss(phi, Re_T0))``. The drag is held for a whole coupling step
    on the particle side (explicit), so this must stay well below 1.
    """
    import math

    from hcsflow import theory

    st = asdict(settings) if isinstance(settings, CFDDEMSettings) else settings
    dem = theory.dem_parameters(phi, restitution, coll_fraction=st["coll_fraction"],
                                dem_substeps=st["dem_substeps"])
    r = (1.0 - phi) * float(theory.beetstra_drag(phi, 0.0))
    if st["thermal_drag"] == "wylie":
        r = max(r, float(theory.r_diss(phi, re_t0, k_form=st["k_form"], eps_m=st["eps_m"])))
    gamma = 3.0 * math.pi * r / (rho_star * re_t0)
    return dem.dt_cfd * gamma / dem.mass


def check_drag_step(phi: float, restitution: float, re_t0: float, rho_star: float,
                    settings: CFDDEMSettings | dict[str, Any], where: str = "") -> None:
    """ConfigError unless :func:`drag_step` is at most :data:`MAX_DRAG_STEP` (a margin of 5
    for denser spots, whose drag is larger)."""
    ratio = drag_step(phi, restitution, re_t0, rho_star, settings)
    if ratio > MAX_DRAG_STEP:
        raise ConfigError(
            f"{where}CFD-DEM at phi = {phi:g}, rho_star = {rho_star:g}, re_t0 = {re_t0:g}: the "
            f"coupling step is {ratio:.3g} of a particle's drag relaxation time, above "
            f"{MAX_DRAG_STEP:g}; the drag is explicit on the particles and would be inaccurate "
            f"or unstable. Raise rho_star or re_t0, or shorten the step (raise cfd_dem."
            f"coll_fraction, in [2, 1000])")
