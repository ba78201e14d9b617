"""Closures and homogeneous-cooling-state (HCSt) theory of the gas-solid HCS.

Units: everything is nondimensional in the particle diameter ``d``, the particle density
``rho_s`` and the initial granular temperature ``T0`` (per unit mass), so ``t* = t sqrt(T0)/d``
and ``y = T/T0``. A case is ``phi`` (mean solids fraction), ``restitution`` (normal coefficient
of restitution ``e``), ``rho_star = rho_s/rho_f`` and ``re_t0 = rho_f d sqrt(T0)/mu_f``.

Sources (see the project's physics reference): Carnahan-Starling contact value; Beetstra, van
der Hoef & Kuipers (2007) mean drag as coded in MFiX ``drag_gs.f``; Wylie, Koch & Ladd (2003)
thermal drag ``R_diss``; van Noije & Ernst second Sonine coefficient; the paper's eqs. 1-2 for
its frozen-state estimate ``Re_Tinf = 3 F*/(2 phi chi rho*)``. The soft-sphere parameters of
its eqs. 1-2 are in :mod:`hcsflow.dem`, the solvers' unit systems in :mod:`hcsflow.units`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hcsflow._checks import check_phi, check_positive, check_restitution, scalar_or_array

KForm = Literal["mfix_exa", "sqrt_phi", "mfix_21_3"]
K_FORMS: tuple[str, ...] = ("mfix_exa", "sqrt_phi", "mfix_21_3")
"""Forms of the thermal drag ``R_diss = R0 + K(phi) Re_T`` (the name says which ``K``):

- ``"mfix_exa"``: ``K = (0.096 + 0.142 phi^0.212)/(1-phi)^4.454`` (Yin, Zenk, Mitrano & Hrenya
  2013, eq. 2.7, as MFiX's ``K_phi`` writes it before zeroing it, and a public MFIX-Exa HCS
  checker uses it), the full Wylie-Koch-Ladd ``R0``; reproduces the paper's Table 1 best; the
  default;
- ``"sqrt_phi"``: ``K = sqrt(0.3 phi)/(1-phi)^3.6``, the full ``R0`` (where this form comes from
  is not traced; it is not MFiX's ``K_phi``, to which it was once attributed);
- ``"mfix_21_3"``: the whole ``R_diss`` of MFiX 21.3's GTSH kinetic theory (its ``G_gtsh``):
  ``K = 0`` ("for compatibility with GTSH JFM (2012)") and ``R0 = 1 + 3 sqrt(phi/2)`` for
  ``phi <= 0.1`` (the full ``R0`` above; :data:`MFIX_DILUTE_R0_PHI`).
"""

MFIX_DILUTE_R0_PHI = 0.1
"""Solids fraction at and below which ``k_form = "mfix_21_3"`` keeps only ``1 + 3 sqrt(phi/2)``
of ``R0``."""

DEFAULT_EPS_M = 0.01
"""Lubrication cut-off ``eps_m`` in ``R0`` (Wylie, Koch & Ladd 2003)."""


def chi(phi: ArrayLike) -> float | NDArray[np.float64]:
    """Radial distribution at contact, Carnahan-Starling: ``chi = (1 - phi/2)/(1 - phi)^3``."""
    p = check_phi(phi)
    return scalar_or_array((1.0 - 0.5 * p) / (1.0 - p) ** 3)


def beetstra_drag(phi: ArrayLike, re: ArrayLike = 0.0) -> float | NDArray[np.float64]:
    """Normalised mean drag ``F(phi, Re)`` of Beetstra, van der Hoef & Kuipers (2007).

    ``F = 10 phi/(1-phi)^2 + (1-phi)^2 (1 + 1.5 sqrt(phi))
    + 0.413 Re/(24 (1-phi)^2) [1/(1-phi) + 3 phi (1-phi) + 8.4 Re^-0.343]
    / [1 + 10^(3 phi) Re^-(1+4 phi)/2]``

    with ``Re = (1-phi) rho_f d |u_g - v|/mu_f`` (MFiX ``DRAG_BVK``). The force on one particle is
    ``3 pi mu_f d (1-phi) F (u_g - v)``. ``F(phi, 0)`` is the paper's Stokes deviation ``F*``.
    """
    p = check_phi(phi)
    r = np.asarray(re, dtype=float)
    if np.any(r < 0.0) or np.any(~np.isfinite(r)):
        raise ValueError(f"re = {re!r} is out of range: must be >= 0 and finite")
    p, r = np.broadcast_arrays(p, r)
    stokes = 10.0 * p / (1.0 - p) ** 2 + (1.0 - p) ** 2 * (1.0 + 1.5 * np.sqrt(p))
    inertial = np.zeros_like(stokes)
    pos = r > 0.0
    if np.any(pos):
        rp, pp = r[pos], p[pos]
        num = 0.413 * rp / (24.0 * (1.0 - pp) ** 2) * (
            1.0 / (1.0 - pp) + 3.0 * pp * (1.0 - pp) + 8.4 * rp ** (-0.343)
        )
        den = 1.0 + 10.0 ** (3.0 * pp) * rp ** (-(1.0 + 4.0 * pp) / 2.0)
        inertial[pos] = num / den
    return scalar_or_array(stokes + inertial)


def beetstra_beta(
    phi: ArrayLike, re: ArrayLike, mu_f: float, diameter: float = 1.0
) -> float | NDArray[np.float64]:
    """Interphase momentum-exchange coefficient per unit volume.

    ``beta = 18 mu_f (1-phi) phi F/d^2``.

    Units: those of ``mu_f/diameter^2``. The drag per unit volume on the solids is
    ``beta (u_g - v_s)``.
    """
    p = check_phi(phi)
    return scalar_or_array(18.0 * mu_f * (1.0 - p) * p * np.asarray(beetstra_drag(p, re))
                            / diameter**2)


def r0(phi: ArrayLike, eps_m: float = DEFAULT_EPS_M, k_form: KForm = "mfix_exa"
       ) -> float | NDArray[np.float64]:
    """Stokes part of the thermal drag (Wylie, Koch & Ladd 2003).

    ``R0 = 1 + 3 sqrt(phi/2) + (135/64) phi ln(phi)
    + 11.26 phi (1 - 5.1 phi + 16.57 phi^2 - 21.77 phi^3) - phi chi ln(eps_m)``; with
    ``k_form = "mfix_21_3"`` only ``1 + 3 sqrt(phi/2)`` at ``phi <= 0.1`` (:data:`K_FORMS`).
    """
    p = check_phi(phi)
    check_positive("eps_m", eps_m)
    _check_k_form(k_form)
    c = np.asarray(chi(p))
    dilute = 1.0 + 3.0 * np.sqrt(p / 2.0)
    val = (
        dilute
        + (135.0 / 64.0) * p * np.log(p)
        + 11.26 * p * (1.0 - 5.1 * p + 16.57 * p**2 - 21.77 * p**3)
        - p * c * math.log(eps_m)
    )
    if k_form == "mfix_21_3":
        val = np.where(p <= MFIX_DILUTE_R0_PHI, dilute, val)
    return scalar_or_array(val)


def _check_k_form(k_form: str) -> None:
    if k_form not in K_FORMS:
        raise ValueError(f"k_form = {k_form!r} is not allowed: must be one of {K_FORMS}")


def k_coefficient(phi: ArrayLike, k_form: KForm = "mfix_exa") -> float | NDArray[np.float64]:
    """Coefficient ``K(phi)`` of the inertial part ``K Re_T`` of ``R_diss`` (:data:`K_FORMS`)."""
    p = check_phi(phi)
    _check_k_form(k_form)
    if k_form == "mfix_exa":
        val = (0.096 + 0.142 * p**0.212) / (1.0 - p) ** 4.454
    elif k_form == "sqrt_phi":
        val = np.sqrt(0.3 * p) / (1.0 - p) ** 3.6
    else:
        val = np.zeros_like(p, dtype=float)
    return scalar_or_array(val)


def r_diss(
    phi: ArrayLike,
    re_t: ArrayLike,
    k_form: KForm = "mfix_exa",
    eps_m: float = DEFAULT_EPS_M,
) -> float | NDArray[np.float64]:
    """Thermal drag ``R_diss(phi, Re_T) = R0(phi) + K(phi) Re_T`` (dimensionless).

    ``Re_T = rho_f d sqrt(T)/mu_f``. The drag on a fluctuating particle is
    ``gamma = 3 pi mu_f d R_diss``.
    """
    rt = np.asarray(re_t, dtype=float)
    if np.any(rt < 0.0):
        raise ValueError(f"re_t = {re_t!r} is out of range: must be >= 0")
    return scalar_or_array(
        np.asarray(r0(phi, eps_m, k_form)) + np.asarray(k_coefficient(phi, k_form)) * rt
    )


def a2(restitution: ArrayLike) -> float | NDArray[np.float64]:
    """Second Sonine coefficient of the HCS (van Noije & Ernst 1998).

    ``a2(e) = 16 (1-e)(1-2e^2)/(81 - 17e + 30 e^2 (1-e))``; about -0.0146 at e = 0.9.
    """
    e = check_restitution(restitution)
    return scalar_or_array(16.0 * (1.0 - e) * (1.0 - 2.0 * e**2)
                            / (81.0 - 17.0 * e + 30.0 * e**2 * (1.0 - e)))


def haff_coefficient(phi: ArrayLike, restitution: ArrayLike) -> float | NDArray[np.float64]:
    """Collisional cooling coefficient ``A_c`` in ``dy/dt* = -A_c y^(3/2)`` (granular HCS).

    ``A_c = (8/sqrt(pi)) phi chi (1 - e^2)(1 + 3 a2/16)``; Haff's rate is
    ``zeta = A_c sqrt(T)/d``.
    """
    p = check_phi(phi)
    e = check_restitution(restitution)
    return scalar_or_array(
        8.0 / math.sqrt(math.pi) * p * np.asarray(chi(p)) * (1.0 - e**2)
        * (1.0 + 3.0 * np.asarray(a2(e)) / 16.0)
    )


@dataclass(frozen=True)
class HCStCoefficients:
    """Coefficients of ``dy/dt* = -A y^(3/2) - B y`` (``y = T/T0``, time in ``t*``).

    ``A = A_c + 36 K(phi)/rho*`` (collisions plus the inertial thermal drag) and
    ``B = 36 R0(phi)/(rho* Re_T0)`` (Stokes thermal drag).
    """

    A: float
    B: float


def hcst_coefficients(
    phi: float,
    restitution: float,
    re_t0: float,
    rho_star: float = 1000.0,
    k_form: KForm = "mfix_exa",
    eps_m: float = DEFAULT_EPS_M,
) -> HCStCoefficients:
    """The HCSt rate coefficients ``A`` and ``B`` (see :class:`HCStCoefficients`).

    From ``dT/dt = -zeta T - (2 gamma/m) T`` with ``gamma = 3 pi mu_f d R_diss`` and
    ``m = rho_s pi d^3/6``: ``2 gamma/m = 36 mu_f R_diss/(rho_s d^2)``, which is
    ``36 R_diss/(rho* Re_T0)`` per unit ``t*``; ``R_diss = R0 + K Re_T0 sqrt(y)``.
    """
    check_positive("re_t0", re_t0)
    check_positive("rho_star", rho_star)
    k = float(k_coefficient(phi, k_form))
    a = float(haff_coefficient(phi, restitution)) + 36.0 * k / rho_star
    b = 36.0 * float(r0(phi, eps_m, k_form)) / (rho_star * re_t0)
    return HCStCoefficients(A=a, B=b)


def temperature_ratio(
    t_star: ArrayLike,
    phi: float,
    restitution: float,
    re_t0: float,
    rho_star: float = 1000.0,
    k_form: KForm = "mfix_exa",
    eps_m: float = DEFAULT_EPS_M,
) -> float | NDArray[np.float64]:
    """HCSt temperature ``T/T0`` at ``t*``, closed form of ``dy/dt* = -A y^(3/2) - B y``.

    ``y(t*) = [exp(B t*/2) (1 + A/B) - A/B]^-2`` (with ``u = y^-1/2``, ``du/dt* = (A + B u)/2``).
    Array-friendly in ``t_star``.
    """
    t = np.asarray(t_star, dtype=float)
    if np.any(t < 0.0):
        raise ValueError(f"t_star = {t_star!r} is out of range: must be >= 0")
    c = hcst_coefficients(phi, restitution, re_t0, rho_star, k_form, eps_m)
    ab = c.A / c.B
    # expm1 keeps full precision for small B t*: u = 1 + (1 + A/B) (exp(B t/2) - 1); past
    # B t*/2 ~ 709 it overflows to inf and T/T0 to its limit 0, which is the right answer
    with np.errstate(over="ignore"):
        u = 1.0 + (1.0 + ab) * np.expm1(0.5 * c.B * t)
    return scalar_or_array(u**-2)


def haff_temperature_ratio(
    t_star: ArrayLike, phi: float, restitution: float
) -> float | NDArray[np.float64]:
    """Haff's law for the granular HCS (``rho* -> infinity``): ``y = (1 + A_c t*/2)^-2``."""
    t = np.asarray(t_star, dtype=float)
    a_c = float(haff_coefficient(phi, restitution))
    return scalar_or_array((1.0 + 0.5 * a_c * t) ** -2)


def frozen_reynolds(phi: float, rho_star: float = 1000.0) -> float:
    """The paper's frozen-state Reynolds number ``Re_Tinf = 3 F*/(2 phi chi rho*)`` (its eq. 3).

    ``F* = F(phi, 0)``, the Stokes deviation of the Beetstra drag.
    """
    check_positive("rho_star", rho_star)
    return float(3.0 * beetstra_drag(phi, 0.0) / (2.0 * phi * chi(phi) * rho_star))


def frozen_time(
    phi: float,
    restitution: float,
    re_t0: float,
    rho_star: float = 1000.0,
    k_form: KForm = "mfix_exa",
    eps_m: float = DEFAULT_EPS_M,
) -> float:
    """Frozen time ``t*_inf``: where the HCSt reaches ``Re_T0 sqrt(y) = Re_Tinf``.

    ``t*_inf = (2/B) ln[(Re_T0/Re_Tinf + A/B)/(1 + A/B)]``. Returns 0.0 when the system starts
    at or below the frozen Reynolds number (``Re_T0 <= Re_Tinf``).
    """
    c = hcst_coefficients(phi, restitution, re_t0, rho_star, k_form, eps_m)
    re_inf = frozen_reynolds(phi, rho_star)
    if re_t0 <= re_inf:
        return 0.0
    ab = c.A / c.B
    return float(2.0 / c.B * math.log((re_t0 / re_inf + ab) / (1.0 + ab)))
