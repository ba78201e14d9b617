r"""GTSH kinetic-theory closures of the gas-solid two-fluid model (monodisperse, frictionless).

GTSH: Garzó, Tenneti, Subramaniam & Hrenya, "Enskog kinetic theory for monodisperse gas-solid
flows", J. Fluid Mech. 712 (2012) 129-168 (equations listed again in Fullmer & Hrenya 2017, the
paper's ``fullmer17b``), in the form MFiX implements as ``KT_TYPE = 'GTSH'``. Equation numbers
``(x.y)`` below are those of GTSH 2012. The code is written from the equations; the closures
shared with the rest of the project (Carnahan-Starling ``chi``, the Beetstra drag ``F``, the
thermal drag ``R_diss = R0 + K Re_T``) are those of :mod:`hcsflow.kinetic.hcst` (its numba twins
here are
tested equal to it to round-off).

Units
-----
Everything is nondimensional in the particle diameter ``d``, the particle density ``rho_s`` and
the initial granular temperature ``T0`` (per unit mass): ``theta = T/T0`` with
``T = <|v'|^2>/3``; velocities in ``sqrt(T0)``; time ``t* = t sqrt(T0)/d``; the particle mass is
``m = pi/6``, the number density ``n = phi/m``. The gas: density ``rho_g = 1/rho*``, viscosity
``mu_g = 1/(rho* Re_T0)`` (so ``rho_g/mu_g = Re_T0``), local thermal Reynolds number
``Re_T = Re_T0 sqrt(theta)``.

Balance equations (what a solver and :mod:`hcsflow.kinetic.linear_stability` both solve)
------------------------------------------------------------------------------------
Solids fraction ``phi``, solids velocity ``u``, gas velocity ``u_g``, gas pressure ``p_g``,
granular temperature ``theta``::

    d(phi)/dt + div(phi u) = 0                                                     (solids mass)
    div(phi u + (1 - phi) u_g) = 0                              (incompressible mixture, gas mass)
    phi (du/dt + u.grad u) = -grad p - phi grad p_g + div tau + beta (u_g - u)  (solids momentum)
    (1-phi)/rho* (du_g/dt + u_g.grad u_g) = -(1-phi) grad p_g + div tau_g - beta (u_g - u)  (gas)
    (3/2) phi (dtheta/dt + u.grad theta) = -div q - p div u + tau : grad u
        - (3/2) phi theta (zeta_0 + zeta_U div u) - (3/2) phi theta (2 gamma/m) + S_ne  (energy)

    tau   = eta (grad u + grad u^T) + (lambda - (2/3) eta) (div u) I
    tau_g = eps_g mu_g (grad u_g + grad u_g^T - (2/3) (div u_g) I),  eps_g = 1 - phi
            (gas_stress "volume_averaged", the default; "mfix": MFiX's, without eps_g)
    q     = -kappa grad theta - mu grad phi

(the solids density ``rho_s = 1`` multiplies the solids inertia and every ``phi theta`` term).
There is no gravity and no friction. The mean drag acts on the mean slip only; the thermal drag
``2 gamma/m`` acts on the fluctuations only; the neighbour effect ``S_ne`` heats them.

Coefficients, as implemented (:func:`gtsh_coefficients`, order :data:`COEFFICIENTS`)
------------------------------------------------------------------------------------
With ``chi = chi(phi)``, ``e`` the restitution, ``a2`` the Sonine coefficient below,
``nu0 = n T/eta0 = (96/5) phi sqrt(theta/pi)`` and ``eta0 = (5/96) sqrt(pi theta)``:

* ``pressure`` ``p = phi theta [1 + 2 (1+e) phi chi]`` (6.14), units ``rho_s T0``;
* ``bulk_viscosity`` ``lambda = (128/(5 pi)) phi^2 chi (1+e) (1 - a2/16) eta0`` (7.5), units
  ``rho_s d sqrt(T0)``;
* ``shear_viscosity`` ``eta = eta_k [1 + (4/5) phi chi (1+e)] + (3/5) lambda`` (7.9) with
  ``eta_k = phi theta [1 - (2/5)(1+e)(1-3e) phi chi]
  / [nu_eta - (zeta_0 - xi/theta - 2 gamma/m)/2]`` (7.7) and
  ``nu_eta = (nu0/4) chi (3-e)(1+e)(1 + 7 a2/16)`` (7.8); units ``rho_s d sqrt(T0)``;
* ``conductivity`` (of ``grad theta``) ``kappa = (15/4) eta0 {kappa_k* [1 + (6/5) phi chi (1+e)]
  + (256/(25 pi)) phi^2 chi (1+e)(1 + 7 a2/16)}`` (7.17) with
  ``kappa_k* = (2/3) nu0 [1 + 2 a2 + (3/5) phi chi (1+e)^2 (2e - 1 + a2 (1+e))]
  / [nu_kappa - 2 zeta_0 - 2 theta d(gamma/m)/dtheta]`` (7.14) (denominator bounded below, see
  (iii) at the end) and
  ``nu_kappa = (nu0/3)(1+e) chi [1 + (33/16)(1-e) + (947 - 579 e) a2/256]`` (7.16); units
  ``rho_s d sqrt(T0)``;
* ``dufour`` (of ``grad phi``; GTSH's ``mu`` multiplies ``grad n`` and is divided by ``m`` here)
  ``mu = (1/m) [1 + (6/5) phi chi (1+e)] (15/4) (eta0 theta/n) {kappa_k* [2 phi d(gamma/m)/dphi
  - phi (dxi/dphi)/theta + zeta_0 (1 + phi chi'/chi)] + nu0 [(2/3) a2 + (4/5) phi chi (1+e)
  (1 + phi chi'/(2 chi)) (e (e-1) + a2 (16 - 3e + 3e^2)/6)]}
  / [nu_kappa - (3/2)(zeta_0 - xi/theta)]`` (7.18)-(7.22); units ``rho_s d T0^(3/2)``;
* ``cooling_rate`` ``zeta_0 = (8/sqrt(pi)) phi chi (1 - e^2)(1 + 3 a2/16) sqrt(theta)`` (6.26),
  units ``sqrt(T0)/d``;
* ``cooling_divergence`` ``zeta_U = 2 phi chi (e^2 - 1) + (25/1024) phi chi^2 (1 - e^2)
  (1 + 3 a2/128) [omega/10 - (1+e) nu0 (1/3 - e) a2/2] / [nu_j + gamma/m + (3/2) xi/theta
  - (3/2) zeta_0]`` (7.25)-(7.29), ``omega = (1+e) nu0 [(1-e^2)(5e-1) - a2 (15e^3 - 3e^2 + 81e
  - 61)/6]``, ``nu_j = (1+e) chi nu0 (241 - 177e + 30e^2 - 30e^3)/192``; dimensionless;
* ``thermal_drag_rate`` ``2 gamma/m = 36 mu_g R_diss(phi, Re_T)/(rho_s d^2) = 36 R_diss/(rho*
  Re_T0)`` with ``gamma = 3 pi mu_g d R_diss`` (8.1), ``R_diss = R0(phi) + K(phi) Re_T``
  (:func:`hcsflow.kinetic.hcst.r_diss`, local ``phi`` and ``Re_T = Re_T0 sqrt(theta)``);
  ``sqrt(T0)/d``.

Sonine coefficient (6.21)-(6.24): ``a2 = (5 mu20 - mu40)/(mu42 - 5 (19 mu20/16 - 3 zeta*/2))``,
``mu20 = sqrt(2 pi) chi (1 - e^2)``, ``mu40 = (9/2 + e^2) mu20``,
``mu42 = (207/32 + 15 e^2/16) mu20 + 2 sqrt(2 pi) chi (1+e)``, ``zeta* = xi/(theta n d^2
sqrt(2 theta))``. With no slip (``xi = 0``) it is exactly van Noije & Ernst's
:func:`hcsflow.kinetic.hcst.a2`, so that the uniform state is the HCSt of
:mod:`hcsflow.kinetic.hcst`.

Neighbour effect (Koch & Sangani 1999; GTSH (8.2)-(8.6)): the source per unit volume is
``S_ne = (3/2) phi xi`` with ``xi = (d |u_g - u|^2/6) (18 mu_g/(rho_s d^2))^2 S*(phi)/sqrt(pi
theta)``, i.e. ``S_ne = 81 phi mu_g^2 |u_g - u|^2 S*/sqrt(pi theta)``,
``S* = R_d^2/(chi (1 + 3.5 sqrt(phi) + 5.9 phi))`` (0 above phi = 0.64356),
``R_d = 10 phi/(1-phi)^3 + (1-phi)(1 + 3 sqrt(phi))`` (8.6). It is quadratic in the slip, so zero
in the HCS and in its linearisation; through ``xi`` it also enters ``a2``, ``eta_k``, ``mu`` and
``zeta_U`` (``slip_squared`` of :func:`gtsh_coefficients`, default 0).

Mean drag (Beetstra et al. 2007, :func:`hcsflow.kinetic.hcst.beetstra_beta`):
``beta = 18 mu_g (1-phi) phi F(phi, Re)`` with ``Re = (1-phi) Re_T0 |u_g - u|``.

What differs from MFiX's GTSH and why: (i) ``K(phi)`` defaults to the MFIX-Exa form
(:data:`hcsflow.kinetic.hcst.K_FORMS`), as the project's HCSt does; MFiX 21.3's GTSH sets
``K = 0`` and keeps only ``1 + 3 sqrt(phi/2)`` of ``R0`` at ``phi <= 0.1``
(``k_form="mfix_21_3"``);
(ii) MFiX sets ``a2 = 0`` for ``Re_T < 2e-4``; here ``a2`` is always (6.21); (iii) the
denominator ``nu_kappa - 2 zeta_0 - 2 theta d(gamma/m)/dtheta`` of ``kappa_k*`` (7.14) falls
through zero in dilute, drag-dominated cells (``nu_kappa`` goes as ``phi``, the drag term does
not: ``phi ~ 2e-4`` at ``rho* = 1000``), where the Chapman-Enskog solution has no meaning; MFiX
floors ``kappa_k`` at zero below that point and keeps the singularity above it. Here the drag
term is capped so that the denominator stays at least half its granular value
``nu_kappa - 2 zeta_0``: this changes nothing without gas nor, at ``rho* = 1000``, above
``phi ~ 5e-4``, and keeps ``kappa`` and ``mu`` finite and ``kappa`` positive for every ``phi``;
(iv) MFiX's gas stress has no ``(1 - phi)`` factor; this model's ``tau_g`` has it by default
(``gas_stress``, :data:`GAS_STRESSES`);
(v) MFiX's comment on (6.24) gives ``5/16`` for the ``e^2`` coefficient of ``mu42``, its code
``15/16``: we use ``15/16``, which reproduces van Noije & Ernst's ``a2`` (``5/16`` does not).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from hcsflow._checks import check_phi, check_positive, check_restitution, scalar_or_array
from hcsflow.kinetic import hcst

#: Names of the values :func:`gtsh_coefficients` returns, in its order.
COEFFICIENTS: tuple[str, ...] = (
    "pressure", "shear_viscosity", "bulk_viscosity", "conductivity", "dufour", "cooling_rate",
    "cooling_divergence", "thermal_drag_rate",
)

#: Forms of the gas stress: ``volume_averaged`` ``tau_g`` with the factor ``eps_g = 1 - phi``
#: (the volume-averaged equations, and OpenFOAM's phase stress; the default), ``mfix`` without
#: it (MFiX's gas stress).
GAS_STRESSES: tuple[str, ...] = ("volume_averaged", "mfix")


def check_gas_stress(gas_stress: str) -> None:
    """Raise ValueError naming ``gas_stress`` unless it is one of :data:`GAS_STRESSES`."""
    if gas_stress not in GAS_STRESSES:
        raise ValueError(f"gas_stress = {gas_stress!r} is not allowed: must be one of "
                         f"{GAS_STRESSES}")

#: Integer codes of the ``K(phi)`` forms (:data:`hcsflow.kinetic.hcst.K_FORMS`) for the numba
#: kernels.
K_FORM_CODES: dict[str, int] = {"mfix_exa": 0, "sqrt_phi": 1, "mfix_21_3": 2}

#: Solids fraction above which ``S* = 0`` (GTSH (8.3)).
S_STAR_MAX_PHI = 0.64356

_MFIX_DILUTE_R0_PHI = hcst.MFIX_DILUTE_R0_PHI
_SQRT_PI = math.sqrt(math.pi)
_SQRT_2PI = math.sqrt(2.0 * math.pi)
_MASS = math.pi / 6.0


# --- numba twins of hcsflow.kinetic.hcst (scalar); tests assert they equal theory's functions
# -------
@numba.njit(cache=True)
def _chi(phi: float) -> float:
    """Carnahan-Starling ``chi = (1 - phi/2)/(1 - phi)^3``."""
    return (1.0 - 0.5 * phi) / (1.0 - phi) ** 3


@numba.njit(cache=True)
def _dchi(phi: float) -> float:
    """``d chi/d phi = (5/2 - phi)/(1 - phi)^4``."""
    return (2.5 - phi) / (1.0 - phi) ** 4


@numba.njit(cache=True)
def _beetstra_f(phi: float, re: float) -> float:
    """Beetstra's ``F(phi, Re)`` (:func:`hcsflow.kinetic.hcst.beetstra_drag`)."""
    f = 10.0 * phi / (1.0 - phi) ** 2 + (1.0 - phi) ** 2 * (1.0 + 1.5 * math.sqrt(phi))
    if re > 0.0:
        num = 0.413 * re / (24.0 * (1.0 - phi) ** 2) * (
            1.0 / (1.0 - phi) + 3.0 * phi * (1.0 - phi) + 8.4 * re ** (-0.343))
        den = 1.0 + 10.0 ** (3.0 * phi) * re ** (-(1.0 + 4.0 * phi) / 2.0)
        f += num / den
    return f


@numba.njit(cache=True)
def _r0(phi: float, eps_m: float, k_form_code: int = 0) -> float:
    """Stokes part ``R0(phi)`` of the thermal drag (:func:`hcsflow.kinetic.hcst.r0`; code 2,
    ``mfix_21_3``: ``1 + 3 sqrt(phi/2)`` at ``phi <= 0.1``)."""
    dilute = 1.0 + 3.0 * math.sqrt(phi / 2.0)
    if k_form_code == 2 and phi <= _MFIX_DILUTE_R0_PHI:
        return dilute
    return (dilute + (135.0 / 64.0) * phi * math.log(phi)
            + 11.26 * phi * (1.0 - 5.1 * phi + 16.57 * phi ** 2 - 21.77 * phi ** 3)
            - phi * _chi(phi) * math.log(eps_m))


@numba.njit(cache=True)
def _phi_dr0(phi: float, eps_m: float, k_form_code: int = 0) -> float:
    """``phi dR0/dphi`` (of :func:`_r0`)."""
    dilute = 1.5 * math.sqrt(phi / 2.0)
    if k_form_code == 2 and phi <= _MFIX_DILUTE_R0_PHI:
        return dilute
    return (dilute + (135.0 / 64.0) * phi * (math.log(phi) + 1.0)
            + 11.26 * phi * (1.0 - 10.2 * phi + 49.71 * phi ** 2 - 87.08 * phi ** 3)
            - phi * math.log(eps_m) * (_chi(phi) + phi * _dchi(phi)))


@numba.njit(cache=True)
def _k_coef(phi: float, k_form_code: int) -> float:
    """``K(phi)`` (:func:`hcsflow.kinetic.hcst.k_coefficient`; codes :data:`K_FORM_CODES`)."""
    if k_form_code == 0:
        return (0.096 + 0.142 * phi ** 0.212) / (1.0 - phi) ** 4.454
    if k_form_code == 1:
        return math.sqrt(0.3 * phi) / (1.0 - phi) ** 3.6
    return 0.0


@numba.njit(cache=True)
def _phi_dk(phi: float, k_form_code: int) -> float:
    """``phi dK/dphi``."""
    k = _k_coef(phi, k_form_code)
    if k_form_code == 0:
        return 0.142 * 0.212 * phi ** 0.212 / (1.0 - phi) ** 4.454 + 4.454 * phi * k / (1.0 - phi)
    if k_form_code == 1:
        return k * (0.5 + 3.6 * phi / (1.0 - phi))
    return 0.0


# --- neighbour effect ---------------------------------------------------------------------------
@numba.njit(cache=True)
def _drag_resistance(phi: float) -> float:
    """``R_d = 10 phi/(1-phi)^3 + (1-phi)(1 + 3 sqrt(phi))`` (GTSH (8.6))."""
    return 10.0 * phi / (1.0 - phi) ** 3 + (1.0 - phi) * (1.0 + 3.0 * math.sqrt(phi))


@numba.njit(cache=True)
def _phi_d_drag_resistance(phi: float) -> float:
    """``phi dR_d/dphi``."""
    return (10.0 * phi * (1.0 + 2.0 * phi) / (1.0 - phi) ** 4
            + 1.5 * (1.0 - phi) * math.sqrt(phi) - phi * (1.0 + 3.0 * math.sqrt(phi)))


@numba.njit(cache=True)
def _s_star(phi: float) -> float:
    """``S* = R_d^2/(chi (1 + 3.5 sqrt(phi) + 5.9 phi))``, 0 at or above 0.64356 (GTSH (8.3))."""
    if phi >= S_STAR_MAX_PHI:
        return 0.0
    return _drag_resistance(phi) ** 2 / (_chi(phi) * (1.0 + 3.5 * math.sqrt(phi) + 5.9 * phi))


@numba.njit(cache=True)
def _phi_ds_star(phi: float) -> float:
    """``phi dS*/dphi``."""
    if phi >= S_STAR_MAX_PHI:
        return 0.0
    rd = _drag_resistance(phi)
    c = _chi(phi)
    den = 1.0 + 3.5 * math.sqrt(phi) + 5.9 * phi
    phi_dden = 1.75 * math.sqrt(phi) + 5.9 * phi
    return (2.0 * rd * _phi_d_drag_resistance(phi) / (c * den)
            - rd ** 2 * (phi * _dchi(phi) / (c ** 2 * den) + phi_dden / (c * den ** 2)))


@numba.njit(cache=True)
def _xi(phi: float, theta: float, slip_squared: float, rho_star: float, re_t0: float) -> float:
    """Neighbour-effect heating ``xi`` (units ``T0^(3/2)/d``, GTSH (8.2)):
    ``xi = 54 mu_g^2 |u_g - u|^2 S*(phi)/sqrt(pi theta)``."""
    mu_g = 1.0 / (rho_star * re_t0)
    return 54.0 * mu_g ** 2 * slip_squared * _s_star(phi) / math.sqrt(math.pi * theta)


@numba.njit(cache=True)
def neighbour_source(phi: float, theta: float, slip_squared: float, rho_star: float,
                     re_t0: float) -> float:
    """Neighbour-effect (Koch & Sangani 1999) source of granular energy per unit volume.

    ``S_ne = (3/2) phi xi = 81 phi mu_g^2 |u_g - u|^2 S*(phi)/sqrt(pi theta)`` (GTSH (8.2),
    module docstring), units ``rho_s T0^(3/2)/d``; ``slip_squared = |u_g - u|^2`` in ``T0``.
    Returns 0 for ``phi <= 0`` or ``theta <= 0``.
    """
    if phi <= 0.0 or theta <= 0.0:
        return 0.0
    return 1.5 * phi * _xi(phi, theta, slip_squared, rho_star, re_t0)


@numba.njit(cache=True)
def mean_drag_beta(phi: float, slip_magnitude: float, rho_star: float, re_t0: float) -> float:
    """Mean drag coefficient per unit volume (Beetstra et al. 2007, as
    :func:`hcsflow.kinetic.hcst.beetstra_beta`): ``beta = 18 mu_g (1-phi) phi F(phi, Re)``,
    ``Re = (1-phi) Re_T0 |u_g - u|``, ``mu_g = 1/(rho* Re_T0)``; units ``rho_s sqrt(T0)/d``.
    The drag on the solids per unit volume is ``beta (u_g - u)``."""
    if phi <= 0.0:
        return 0.0
    mu_g = 1.0 / (rho_star * re_t0)
    re = (1.0 - phi) * re_t0 * slip_magnitude
    return 18.0 * mu_g * (1.0 - phi) * phi * _beetstra_f(phi, re)


@numba.njit(cache=True)
def sonine_a2(restitution: float, chi: float, zeta_star: float) -> float:
    """Sonine coefficient ``a2`` of GTSH (6.21)-(6.24) (module docstring); ``zeta* = 0``: van
    Noije & Ernst's ``a2(e)``."""
    e = restitution
    mu20 = _SQRT_2PI * chi * (1.0 - e * e)
    mu40 = (4.5 + e * e) * mu20
    mu42 = (6.46875 + 0.9375 * e * e) * mu20 + 2.0 * _SQRT_2PI * chi * (1.0 + e)
    return (5.0 * mu20 - mu40) / (mu42 - 5.0 * (19.0 / 16.0 * mu20 - 1.5 * zeta_star))


@numba.njit(cache=True)
def gtsh_coefficients(phi: float, theta: float, restitution: float, rho_star: float,
                      re_t0: float, eps_m: float, k_form_code: int, slip_squared: float = 0.0
                      ) -> tuple[float, float, float, float, float, float, float, float]:
    """The GTSH coefficients at one state, in the order of :data:`COEFFICIENTS`.

    Arguments: ``phi`` solids fraction, ``theta = T/T0``, ``restitution`` ``e``, ``rho_star``
    ``rho_s/rho_g``, ``re_t0`` ``Re_T0``, ``eps_m`` lubrication cut-off of ``R0``, ``k_form_code``
    (:data:`K_FORM_CODES`), optional ``slip_squared`` ``|u_g - u|^2`` (enters through the
    neighbour-effect ``xi``; 0: the zero-slip coefficients). Returns (pressure, shear viscosity,
    bulk viscosity, conductivity of ``grad theta``, Dufour-like coefficient of ``grad phi``,
    ``zeta_0``, ``zeta_U``, ``2 gamma/m``): equations and units in the module docstring. All are
    0 for ``phi <= 0`` or ``theta <= 0``.
    """
    if phi <= 0.0 or theta <= 0.0:
        return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    e = restitution
    mu_g = 1.0 / (rho_star * re_t0)
    n = phi / _MASS
    sq = math.sqrt(theta)
    c = _chi(phi)
    phi_dlnchi = phi * _dchi(phi) / c
    re_t = re_t0 * sq

    # gas: thermal drag gamma/m = 18 mu_g R_diss (8.1), its derivatives; neighbour effect xi
    k_phi = _k_coef(phi, k_form_code)
    gamma_m = 18.0 * mu_g * (_r0(phi, eps_m, k_form_code) + k_phi * re_t)
    theta_dgamma_m = 9.0 * mu_g * k_phi * re_t
    phi_dgamma_m = 18.0 * mu_g * (_phi_dr0(phi, eps_m, k_form_code)
                                  + re_t * _phi_dk(phi, k_form_code))
    xi = _xi(phi, theta, slip_squared, rho_star, re_t0)
    s_star = _s_star(phi)
    phi_dxi = xi * _phi_ds_star(phi) / s_star if s_star > 0.0 else 0.0

    # zeroth order: Sonine coefficient (6.21), cooling rate (6.26), pressure (6.14)
    zeta_star = xi / (theta * n * math.sqrt(2.0 * theta))
    a2 = sonine_a2(e, c, zeta_star)
    zeta0 = 8.0 / _SQRT_PI * phi * c * (1.0 - e * e) * (1.0 + 3.0 * a2 / 16.0) * sq
    pressure = phi * theta * (1.0 + 2.0 * (1.0 + e) * phi * c)

    # viscosities (7.3)-(7.9)
    nu0 = 96.0 / 5.0 * phi * sq / _SQRT_PI
    eta0 = 5.0 / 96.0 * _SQRT_PI * sq
    nu_eta = 0.25 * nu0 * c * (3.0 - e) * (1.0 + e) * (1.0 + 7.0 * a2 / 16.0)
    eta_k = (phi * theta * (1.0 - 0.4 * (1.0 + e) * (1.0 - 3.0 * e) * phi * c)
             / (nu_eta - 0.5 * (zeta0 - xi / theta - 2.0 * gamma_m)))
    bulk = 128.0 / (5.0 * math.pi) * phi * phi * c * (1.0 + e) * (1.0 - a2 / 16.0) * eta0
    shear = eta_k * (1.0 + 0.8 * phi * c * (1.0 + e)) + 0.6 * bulk

    # conductivity (7.12)-(7.17), of grad theta
    nu_kappa = nu0 * (1.0 + e) * c / 3.0 * (
        1.0 + 33.0 / 16.0 * (1.0 - e) + (947.0 - 579.0 * e) / 256.0 * a2)
    # GTSH's denominator changes sign in dilute, drag-dominated cells (phi ~ 2e-4 at
    # rho* = 1000): the thermal-drag term is capped at half the granular denominator
    den_granular = nu_kappa - 2.0 * zeta0
    den_kappa = max(den_granular - 2.0 * theta_dgamma_m, 0.5 * den_granular)
    kappa_k_star = (2.0 / 3.0 * nu0 / den_kappa
                    * (1.0 + 2.0 * a2 + 0.6 * phi * c * (1.0 + e) ** 2
                       * (2.0 * e - 1.0 + a2 * (1.0 + e))))
    collisional = 1.0 + 1.2 * phi * c * (1.0 + e)
    conductivity = 3.75 * eta0 * (kappa_k_star * collisional
                                  + 10.24 / math.pi * phi * phi * c * (1.0 + e)
                                  * (1.0 + 7.0 * a2 / 16.0))

    # Dufour-like coefficient (7.18)-(7.22), of grad n, then of grad phi (n = phi/m)
    rates = 2.0 * phi_dgamma_m - phi_dxi / theta + zeta0 * (1.0 + phi_dlnchi)
    sonine = (2.0 / 3.0 * a2 + 0.8 * phi * c * (1.0 + e) * (1.0 + 0.5 * phi_dlnchi)
              * (e * (e - 1.0) + a2 / 6.0 * (16.0 - 3.0 * e + 3.0 * e * e)))
    mu_k = (3.75 * eta0 * theta / n * (kappa_k_star * rates + nu0 * sonine)
            / (nu_kappa - 1.5 * (zeta0 - xi / theta)))
    dufour = mu_k * collisional / _MASS

    # first-order cooling rate zeta_U (7.25)-(7.29)
    omega = (1.0 + e) * nu0 * ((1.0 - e * e) * (5.0 * e - 1.0)
                               - a2 / 6.0 * (15.0 * e ** 3 - 3.0 * e * e + 81.0 * e - 61.0))
    nu_j = (1.0 + e) / 192.0 * c * nu0 * (241.0 - 177.0 * e + 30.0 * e * e - 30.0 * e ** 3)
    rho10 = 2.0 * c * phi * (e * e - 1.0)
    rho11 = (25.0 / 1024.0 * phi * c * c * (1.0 - e * e) * (1.0 + 3.0 / 128.0 * a2)
             * (omega / 10.0 - (1.0 + e) * nu0 * (1.0 / 3.0 - e) * a2 / 2.0)
             / (nu_j + gamma_m + 1.5 * xi / theta - 1.5 * zeta0))
    return (pressure, shear, bulk, conductivity, dufour, zeta0, rho10 + rho11, 2.0 * gamma_m)


@numba.njit(cache=True)
def _fill(phi: NDArray[np.float64], theta: NDArray[np.float64],
          slip_squared: NDArray[np.float64], restitution: float, rho_star: float, re_t0: float,
          eps_m: float, k_form_code: int, out: NDArray[np.float64]) -> None:
    for i in range(phi.shape[0]):
        c = gtsh_coefficients(phi[i], theta[i], restitution, rho_star, re_t0, eps_m,
                              k_form_code, slip_squared[i])
        for q in range(8):
            out[q, i] = c[q]


# --- Python interface ----------------------------------------------------------------------------
@dataclass(frozen=True)
class GtshParameters:
    """The constants of the model: restitution ``e``, density ratio ``rho* = rho_s/rho_g``,
    initial thermal Reynolds number ``Re_T0 = rho_g d sqrt(T0)/mu_g``, the lubrication cut-off
    ``eps_m`` of ``R0``, the ``K(phi)`` form (:data:`hcsflow.kinetic.hcst.K_FORMS`), whether the
    neighbour effect is on (off: ``xi = 0`` and no source, whatever the slip) and the gas stress
    (:data:`GAS_STRESSES`)."""

    restitution: float
    rho_star: float
    re_t0: float
    eps_m: float = hcst.DEFAULT_EPS_M
    k_form: hcst.KForm = "mfix_exa"
    neighbour_effect: bool = True
    gas_stress: str = "volume_averaged"

    def __post_init__(self) -> None:
        check_restitution(self.restitution)
        check_positive("rho_star", self.rho_star)
        check_positive("re_t0", self.re_t0)
        check_positive("eps_m", self.eps_m)
        if self.k_form not in K_FORM_CODES:
            raise ValueError(f"k_form = {self.k_form!r} is not allowed: must be one of "
                             f"{tuple(K_FORM_CODES)}")
        check_gas_stress(self.gas_stress)

    @property
    def k_form_code(self) -> int:
        """The code of ``k_form`` for the numba kernels (:data:`K_FORM_CODES`)."""
        return K_FORM_CODES[self.k_form]

    @property
    def gas_density(self) -> float:
        """``rho_g = 1/rho*`` (units ``rho_s``)."""
        return 1.0 / self.rho_star

    @property
    def gas_viscosity(self) -> float:
        """``mu_g = 1/(rho* Re_T0)`` (units ``rho_s d sqrt(T0)``)."""
        return 1.0 / (self.rho_star * self.re_t0)


@dataclass(frozen=True)
class GtshCoefficients:
    """The coefficients of :data:`COEFFICIENTS` as arrays of the broadcast shape of the
    arguments (units in the module docstring)."""

    pressure: NDArray[np.float64]
    shear_viscosity: NDArray[np.float64]
    bulk_viscosity: NDArray[np.float64]
    conductivity: NDArray[np.float64]
    dufour: NDArray[np.float64]
    cooling_rate: NDArray[np.float64]
    cooling_divergence: NDArray[np.float64]
    thermal_drag_rate: NDArray[np.float64]

    def as_dict(self) -> dict[str, NDArray[np.float64]]:
        """The coefficients by name."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


def coefficients(phi: ArrayLike, theta: ArrayLike, params: GtshParameters,
                 slip_squared: ArrayLike = 0.0) -> GtshCoefficients:
    """:func:`gtsh_coefficients` on arrays (broadcast), as a :class:`GtshCoefficients`.

    ``phi`` in (0, 1), ``theta > 0`` (``T/T0``), ``slip_squared = |u_g - u|^2 >= 0`` (in ``T0``;
    ignored when ``params.neighbour_effect`` is off).
    """
    p = check_phi(phi)
    th = check_positive("theta", theta)
    w2 = np.asarray(slip_squared, dtype=float)
    if np.any(w2 < 0.0) or np.any(~np.isfinite(w2)):
        raise ValueError(f"slip_squared = {slip_squared!r} is out of range: must be >= 0")
    if not params.neighbour_effect:
        w2 = np.zeros_like(w2)
    p, th, w2 = np.broadcast_arrays(p, th, w2)
    shape = p.shape
    out = np.empty((len(COEFFICIENTS), p.size))
    _fill(np.ascontiguousarray(p.ravel()), np.ascontiguousarray(th.ravel()),
          np.ascontiguousarray(w2.ravel()), float(params.restitution), float(params.rho_star),
          float(params.re_t0), float(params.eps_m), params.k_form_code, out)
    return GtshCoefficients(*(row.reshape(shape) for row in out))


def mean_drag(phi: ArrayLike, slip_magnitude: ArrayLike, params: GtshParameters
              ) -> float | NDArray[np.float64]:
    """Mean drag coefficient ``beta(phi, |u_g - u|)`` per unit volume (units
    ``rho_s sqrt(T0)/d``), :func:`hcsflow.kinetic.hcst.beetstra_beta` with
    ``Re = (1-phi) Re_T0 |u_g - u|`` and ``mu_g = 1/(rho* Re_T0)``."""
    p = check_phi(phi)
    slip = np.asarray(slip_magnitude, dtype=float)
    return hcst.beetstra_beta(p, (1.0 - p) * params.re_t0 * np.abs(slip),
                                params.gas_viscosity)


def thermal_drag_rate(phi: ArrayLike, theta: ArrayLike, params: GtshParameters
                      ) -> float | NDArray[np.float64]:
    """``2 gamma/m = 36 R_diss(phi, Re_T0 sqrt(theta))/(rho* Re_T0)`` (per ``t*``), with
    :func:`hcsflow.kinetic.hcst.r_diss` at the local ``phi`` and ``Re_T``."""
    th = check_positive("theta", theta)
    rd = np.asarray(hcst.r_diss(phi, params.re_t0 * np.sqrt(th), params.k_form, params.eps_m))
    return scalar_or_array(36.0 * rd / (params.rho_star * params.re_t0))


def neighbour(phi: ArrayLike, theta: ArrayLike, slip_squared: ArrayLike, params: GtshParameters
              ) -> NDArray[np.float64]:
    """Neighbour-effect source per unit volume (:func:`neighbour_source`) on arrays; zero when
    ``params.neighbour_effect`` is off."""
    p = check_phi(phi)
    th = check_positive("theta", theta)
    p, th, w2 = np.broadcast_arrays(p, th, np.asarray(slip_squared, dtype=float))
    if not params.neighbour_effect:
        return np.zeros(p.shape)
    out = np.array([neighbour_source(float(a), float(b), float(c), params.rho_star,
                                     params.re_t0) for a, b, c in zip(p.ravel(), th.ravel(),
                                                                      w2.ravel(), strict=True)])
    return out.reshape(p.shape)


def uniform_cooling_rate(phi: ArrayLike, theta: ArrayLike, params: GtshParameters
                         ) -> NDArray[np.float64]:
    """``d theta/dt*`` of the uniform state at zero slip, from the energy equation:
    ``-(zeta_0 + 2 gamma/m) theta``; equals ``-(A theta^(3/2) + B theta)`` of
    :func:`hcsflow.kinetic.hcst.hcst_coefficients`."""
    c = coefficients(phi, theta, params)
    return -(c.cooling_rate + c.thermal_drag_rate) * np.asarray(theta, dtype=float)


def describe(params: GtshParameters) -> dict[str, Any]:
    """The parameters as a flat dict (for metadata of outputs)."""
    return {f.name: getattr(params, f.name) for f in fields(params)}
