"""Soft-sphere DEM parameters of the paper's eqs. 1-2, and the CFD-DEM coupling-step check.

Units: the inputs' (by default ``d = rho_s = T0 = 1``, so times are ``t*``). The mean free time
of the HCS, ``tau_coll = d/(24 phi chi) sqrt(pi/T0)``, sets the contact duration
``dt_coll = tau_coll/coll_fraction`` (10 in the paper), the spring ``k_n = m_eff (pi^2 +
ln^2 e)/dt_coll^2`` and the dashpot ``gamma_n = 2 m_eff (-ln e)/dt_coll``, so that a binary
contact lasts ``dt_coll`` and has restitution ``e``; ``dt_cfd = dt_coll`` and ``dt_dem =
dt_coll/dem_substeps`` (20 in the paper).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from hcsflow._checks import check_phi, check_positive, check_restitution
from hcsflow.kinetic.hcst import DEFAULT_EPS_M, KForm, beetstra_drag, chi, r_diss


@dataclass(frozen=True)
class DEMParameters:
    """Linear spring-dashpot parameters of the paper's eqs. 1-2, in the units of the inputs.

    Attributes: ``tau_coll`` mean free time ``d/(24 phi chi) sqrt(pi/T0)``; ``dt_coll`` contact
    duration ``tau_coll/10``; ``mass`` ``rho_s pi d^3/6``; ``m_eff`` ``m/2``; ``k_n``
    ``m_eff (pi^2 + ln^2 e)/dt_coll^2``; ``gamma_n`` dashpot coefficient
    ``2 m_eff (-ln e)/dt_coll`` (force ``gamma_n v_n``); ``gamman_per_mass`` ``gamma_n/m_eff``
    (LIGGGHTS ``hooke/stiffness`` ``gamman`` without ``absolute_damping``); ``dt_cfd = dt_coll``;
    ``dt_dem = dt_coll/dem_substeps`` (20 in the paper).
    """

    tau_coll: float
    dt_coll: float
    mass: float
    m_eff: float
    k_n: float
    gamma_n: float
    gamman_per_mass: float
    dt_cfd: float
    dt_dem: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def dem_parameters(
    phi: float,
    restitution: float,
    diameter: float = 1.0,
    density: float = 1.0,
    t0: float = 1.0,
    coll_fraction: float = 10.0,
    dem_substeps: int = 20,
) -> DEMParameters:
    """Soft-sphere parameters of the paper's eqs. 1-2 (default units: d = rho_s = T0 = 1).

    ``coll_fraction`` is the ratio ``tau_coll/dt_coll`` (10 in the paper) and ``dem_substeps`` the
    ratio ``dt_coll/dt_dem`` (20 in the paper). With these ``k_n`` and ``gamma_n`` a binary
    contact lasts exactly ``dt_coll`` and has restitution ``e``.
    """
    check_phi(phi)
    e = float(check_restitution(restitution))
    for name, val in (("diameter", diameter), ("density", density), ("t0", t0),
                      ("coll_fraction", coll_fraction)):
        check_positive(name, val)
    if int(dem_substeps) != dem_substeps or dem_substeps < 1:
        raise ValueError(
            f"dem_substeps = {dem_substeps!r} is out of range: must be an integer >= 1"
        )
    tau = diameter / (24.0 * phi * float(chi(phi))) * math.sqrt(math.pi / t0)
    dt_coll = tau / coll_fraction
    mass = density * math.pi * diameter**3 / 6.0
    m_eff = 0.5 * mass
    ln_e = math.log(e)
    k_n = m_eff * (math.pi**2 + ln_e**2) / dt_coll**2
    gamma_n = 2.0 * m_eff * (-ln_e) / dt_coll
    return DEMParameters(
        tau_coll=tau,
        dt_coll=dt_coll,
        mass=mass,
        m_eff=m_eff,
        k_n=k_n,
        gamma_n=gamma_n,
        gamman_per_mass=gamma_n / m_eff,
        dt_cfd=dt_coll,
        dt_dem=dt_coll / dem_substeps,
    )


def drag_step_ratio(
    phi: float,
    restitution: float,
    re_t0: float,
    rho_star: float = 1000.0,
    coll_fraction: float = 10.0,
    thermal_drag: bool = False,
    k_form: KForm = "mfix_exa",
    eps_m: float = DEFAULT_EPS_M,
) -> float:
    """``dt_cfd/tau_p``: the CFD-DEM coupling step over a particle's drag relaxation time.

    ``tau_p = m/gamma``, ``m = pi/6``, ``gamma = 3 pi mu_f R`` at the mean solids fraction,
    ``mu_f = 1/(rho* Re_T0)`` (units ``d = rho_s = T0 = 1``), ``R = (1-phi) F(phi, 0)``
    (Beetstra), or ``max(R, R_diss(phi, Re_T0))`` with the thermal drag; ``dt_cfd`` of
    :func:`dem_parameters`. A drag held for a whole step must keep this well below 1.
    """
    dem = dem_parameters(phi, restitution, coll_fraction=coll_fraction)
    r = (1.0 - phi) * float(beetstra_drag(phi, 0.0))
    if thermal_drag:
        r = max(r, float(r_diss(phi, re_t0, k_form=k_form, eps_m=eps_m)))
    gamma = 3.0 * math.pi * r / (float(check_positive("rho_star", rho_star))
                                 * float(check_positive("re_t0", re_t0)))
    return dem.dt_cfd * gamma / dem.mass
