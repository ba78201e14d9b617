"""KT-TFM closures: the kinetic-theory models of ``constant/``, the GTSH thermal drag of
``system/fvOptions``, and the SI unit system of the case.

Units: OpenFOAM works in SI; the nondimensional case (``d``, ``rho_s``, ``T0``) is mapped by
:func:`hcsflow.units.si_units` (:func:`solver_units`; air-like gas and ``d = 100 um`` by
default: only ``rho* = rho_s/rho_f`` and ``Re_T0 = rho_f d sqrt(T0)/mu_f`` matter). Time
``t* = t sqrt(T0)/d``.

Closures (``constant/``)
------------------------
* Mean drag: ``Beetstra`` (v1912 codes ``K = 0.75 CdRe mu_f/d^2 phi`` with
  ``CdRe = 24 (1-phi) [F0 + F1(Re)]``, i.e. ``K = 18 mu_f phi (1-phi) F(phi, Re)/d^2``, the
  same ``beta`` as :func:`hcsflow.kinetic.hcst.beetstra_beta`; :func:`beta_si`);
  ``swarmCorrection none``.
* Kinetic theory with the Theta equation solved (``equilibrium off``), radial distribution
  ``CarnahanStarling`` (``g0 = 1/(1-phi) + 3 phi/(2(1-phi)^2) + phi^2/(2(1-phi)^3)``, identical
  to ``chi = (1 - phi/2)/(1 - phi)^3``), friction off (``alphaMinFriction = alphaMax``, which no
  state reaches).
* Closest to GTSH (Garzo, Tenneti, Subramaniam & Hrenya 2012), among what v1912 offers:
  granular pressure ``Lun``: ``p_s = rho_s phi Theta [1 + 2 (1+e) phi g0]``, exactly the GTSH/
  Enskog equation of state (``SyamlalRogersOBrien`` drops the kinetic part ``rho_s phi
  Theta``). Viscosity ``Syamlal``: its kinetic part carries the inelastic factor
  ``[1 + (2/5)(1+e)(3e-1) phi g0]/(3-e)`` of the Garzo-Dufty (1999) Enskog solution on which
  GTSH builds (``Gidaspow`` and ``HrenyaSinclair`` use the elastic dilute value with a
  ``1/((1+e) g0)`` factor, the latter with a riser mean-free-path limiter). Conductivity
  ``Syamlal``: the inelastic ``eta = (1+e)/2``, ``(41 - 33 eta)`` form of the same family.
  Not expressible in v1912 and so absent: the GTSH gas-phase corrections of the transport
  coefficients, the density-gradient (Dufour-like) heat flux ``-mu grad(phi)``, the
  ``(1 + 3 a2/16)`` Sonine factor of the cooling rate and the ``zeta`` of the Navier-Stokes
  coefficients of a driven, inelastic gas; so the TFM onset of clustering is expected to
  differ from GTSH linear stability (the paper's KT-TFM used MFiX's GTSH implementation).

GTSH thermal drag (``system/fvOptions``)
----------------------------------------
OpenFOAM's Theta equation in a uniform state reads (measured on v1912, see the project notes)
``1.5 phi rho_s dTheta/dt = -gamma_c Theta - 3 beta Theta + Sp Theta`` with ``gamma_c`` the
collisional dissipation (Haff's rate without the ``(1 + 3 a2/16)`` factor) and ``beta`` the mean
drag coefficient; GTSH damps with ``2 gamma/m = 36 mu_f R_diss/(rho_s d^2)``,
``R_diss = R0 + K Re_T``. With a ``scalarSemiImplicitSource`` of constant ``Sp`` on
``Theta.particles``, ``Sp = 3 beta - 1.5 phi rho_s B'`` turns the drag damping into ``B'``.
``B'`` is piecewise constant in time (one source per segment with ``timeStart``/``duration``;
v1912 has no time-varying ``Sp``), :func:`thermal_drag_schedule`:

    B'(t*) [per t*] = 36 R0/(rho* Re_T0) + [36 K/rho* + A_c0 (3 a2/16)] <sqrt(y_HCSt)>_segment

where ``<sqrt(y_HCSt)>`` is the exact mean of ``sqrt(T/T0)`` of the GTSH HCSt closed form
(:func:`hcsflow.kinetic.hcst.temperature_ratio`) over the segment and ``A_c0 = (8/sqrt(pi)) phi chi
(1 - e^2)`` is OpenFOAM's collisional coefficient (:func:`openfoam_collision_coefficient`), so
the second term also restores the Sonine factor. What is left (documented limitation, measured
by the tests): the ``sqrt(Theta)`` dependence enters on the *theory's* trajectory, not on the
solved Theta (exact for the uniform HCSt, open-loop otherwise); ``Sp`` is one number for every
cell, computed at the mean ``phi`` and at zero slip (``F(phi, 0)``), so in a clustered state the
correction is not local (cells of other ``alpha`` keep ``3 beta(alpha) - 3 beta(phi)`` of the
OpenFOAM drag sink, and the Reynolds-number part of ``F`` remains); the slip production term
``J2`` of OpenFOAM is kept. ``thermal_drag="openfoam"`` switches the correction off
(``3 beta Theta`` only; :func:`openfoam_drag_rate` is that damping per ``t*``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hcsflow.backends.tfm.settings import TfmSettings
from hcsflow.case import RunCase
from hcsflow.units import si_units


@dataclass(frozen=True)
class ScheduleSegment:
    """One piece of the correction: damping rate ``rate`` (per ``t*``) on ``[t_start, t_stop)``
    and the ``Sp`` (SI, ``kg m^-3 s^-1``) that gives it."""

    t_start: float
    t_stop: float
    rate: float
    sp: float


def openfoam_collision_coefficient(phi: float, restitution: float) -> float:
    """OpenFOAM's collisional cooling ``A_c0 = (8/sqrt(pi)) phi g0 (1 - e^2)`` (no Sonine
    factor): ``dy/dt* = -A_c0 y^(3/2)`` from ``gammaCoeff = 12 (1-e^2) phi^2 rho_s g0
    sqrt(Theta)/(d sqrt(pi))``."""
    from hcsflow.kinetic import hcst

    return float(8.0 / math.sqrt(math.pi) * phi * hcst.chi(phi) * (1.0 - restitution**2))


def openfoam_drag_rate(phi: float, re_t0: float, rho_star: float) -> float:
    """OpenFOAM's drag damping of Theta per ``t*``: ``3 beta/(1.5 phi rho_s)`` at zero slip,
    ``= 36 (1-phi) F(phi, 0)/(rho* Re_T0)`` (per unit ``t*``)."""
    from hcsflow.kinetic import hcst

    return float(36.0 * (1.0 - phi) * hcst.beetstra_drag(phi, 0.0) / (rho_star * re_t0))


def thermal_drag_schedule(case: RunCase, settings: TfmSettings) -> list[ScheduleSegment]:
    """Piecewise-constant GTSH damping rate ``B'(t*)`` and its ``Sp`` (see the module doc).

    Segment ends are placed where ``sqrt(y_HCSt)`` has changed by ``schedule_tolerance``
    (relative) since the segment start; each segment's rate uses the exact segment mean of
    ``sqrt(y_HCSt)``: with ``u = y^-1/2``, ``du/dt* = (A + B u)/2``, so
    ``int sqrt(y) dt* = int 2 du/(u (A + B u)) = (2/A) [ln(u/(A + B u))]_{u(t0)}^{u(t1)}``.
    The last segment runs to ``t_end``.
    """
    from hcsflow.kinetic import hcst

    coef = hcst.hcst_coefficients(case.phi, case.restitution, case.re_t0, case.rho_star,
                                    settings.k_form, settings.eps_m)  # type: ignore[arg-type]
    k = float(hcst.k_coefficient(case.phi, settings.k_form))  # type: ignore[arg-type]
    a_c0 = openfoam_collision_coefficient(case.phi, case.restitution)
    sonine = 3.0 * float(hcst.a2(case.restitution)) / 16.0
    inertial = 36.0 * k / case.rho_star + a_c0 * sonine
    ab = coef.A / coef.B

    def u_of(t: float) -> float:
        return 1.0 + (1.0 + ab) * math.expm1(0.5 * coef.B * t)

    def t_of_u(u: float) -> float:
        return 2.0 / coef.B * math.log1p((u - 1.0) / (1.0 + ab))

    units = solver_units(case, settings)
    beta = 3.0 * beta_si(case, settings)
    mass = 1.5 * case.phi * units.density
    segments: list[ScheduleSegment] = []
    t0 = 0.0
    while t0 < case.t_end:
        u0 = u_of(t0)
        t1 = min(case.t_end, t_of_u(u0 * (1.0 + settings.schedule_tolerance)))
        if case.t_end - t1 < 1e-9 * case.t_end:
            t1 = case.t_end
        u1 = u_of(t1)
        mean_sqrt_y = (2.0 / coef.A) * math.log(u1 * (coef.A + coef.B * u0)
                                                / (u0 * (coef.A + coef.B * u1))) / (t1 - t0)
        rate = coef.B + inertial * mean_sqrt_y
        sp = beta - mass * rate / units.time
        segments.append(ScheduleSegment(t0, t1, rate, sp))
        t0 = t1
    return segments


def solver_units(case: RunCase, settings: TfmSettings):  # -> hcsflow.units.SolverUnits
    """The SI unit system of the case (:func:`hcsflow.units.si_units`)."""

    return si_units(case.re_t0, case.rho_star, settings.diameter, settings.gas_density,
                           settings.gas_viscosity)


def beta_si(case: RunCase, settings: TfmSettings) -> float:
    """OpenFOAM's Beetstra ``K`` at ``phi`` and zero slip, ``kg m^-3 s^-1``:
    ``18 mu_f phi (1-phi) F(phi, 0)/d^2``."""
    from hcsflow.kinetic import hcst

    return float(hcst.beetstra_beta(case.phi, 0.0, settings.gas_viscosity, settings.diameter))
