r"""Linear stability of the gas-solid homogeneous cooling state (HCSt) with the GTSH model.

The balance equations are those of :mod:`hcsflow.kinetic.gtsh` (units ``d``, ``rho_s``, ``T0``; time
``t*``), linearised about the HCSt: uniform ``phi0``, ``u = u_g = 0``, ``theta_H(t*)`` the closed
form of :func:`hcsflow.kinetic.hcst.temperature_ratio` (the uniform energy equation of
:mod:`hcsflow.kinetic.gtsh` is exactly ``dtheta/dt* = -A theta^(3/2) - B theta``). Perturbations go
as
``exp(i k.x)``, ``k = |k|`` in ``1/d``.

Scaled variables (as Garzó and GTSH do, those in which the HCSt is steady)
--------------------------------------------------------------------------
``rho^ = dphi/phi0``, ``T^ = dtheta/theta_H``, ``u^ = du/sqrt(theta_H)`` (solids and gas
velocities alike), ``w^ = i k.du/(k sqrt(theta_H))`` (longitudinal). Time stays ``t*``, so the
matrices below are in ``1/t*``. With ``Gamma = zeta_0 + 2 gamma/m`` the HCSt cooling rate
(``dln theta_H/dt* = -Gamma``) and every coefficient at ``(phi0, theta_H)``, zero slip:

Transversal (shear, vortex) modes, ``u^`` of solids and gas perpendicular to ``k``::

    d/dt [u^, u^_g] = [[-nu k^2 - b_s + Gamma/2,  b_s                        ],
                       [ b_g,                     -nu_g k^2 - b_g + Gamma/2 ]] [u^, u^_g]

``nu = eta/phi0``, ``b_s = beta0/phi0``, ``b_g = beta0 rho*/(1-phi0)``,
``nu_g = mu_s,g rho*/(1-phi0)``, ``beta0 = beta(phi0, 0)``; ``mu_s,g`` is the viscosity of the
gas stress: ``(1-phi0) mu_g`` (``gas_stress = "volume_averaged"``, the default) or ``mu_g``
(``"mfix"``; :data:`hcsflow.kinetic.gtsh.GAS_STRESSES`).

Longitudinal (clustering) modes, ``(rho^, T^, w^)``; mixture continuity gives
``u_g = -phi0 u/(1-phi0)``, the gas momentum gives ``p_g``, which is eliminated::

    d rho^/dt = -k sqrt(theta) w^
    d T^/dt   = -(2 k^2 mu/(3 theta) + phi0 dGamma/dphi) rho^
                - (2 k^2 kappa/(3 phi0) + theta dGamma/dtheta) T^
                - 2 k (p + (3/2) phi0 zeta_U theta)/(3 phi0 sqrt(theta)) w^
    d w^/dt   = k (phi0 dp/dphi rho^ + p T^)/(rho_eff sqrt(theta))
                + [Gamma/2 - (eta_L k^2 + beta_eff)/rho_eff] w^

with ``rho_eff = phi0 + phi0^2/(rho* (1-phi0))`` (solids plus the counterflowing gas),
``eta_L = (4/3) eta + lambda + (4/3) mu_s,g phi0^2/(1-phi0)^2`` and
``beta_eff = beta0/(1-phi0)^2`` (the counterflow slip is ``u/(1-phi0)``; the solids feel the drag
and ``-phi0 grad p_g``).

Variant ``gas="at_rest"`` (the gas unperturbed, a passive background): ``b_g`` row dropped
(``u_g = 0``), ``rho_eff = phi0``, ``eta_L = (4/3) eta + lambda``, ``beta_eff = beta0``. Our
reading of the paper's reference ``garzo16`` (Garzó, Fullmer, Hrenya & Yin 2016) is that it
linearises the solids equations with the gas phase unperturbed; the default
``gas="two_fluid"`` is the model the two-fluid solver integrates (the gas has inertia
``1/rho*`` and viscosity, drag coupling, incompressible mixture continuity).

Growth rates in physical variables
----------------------------------
The HCSt is not steady in physical variables, and with the gas not even in the scaled ones
(``theta_H`` sets the ratio of the drag to the collision rates), so eigenvalues are
instantaneous (quasi-static). In terms of the dominant scaled eigenvalue ``s(k, t*)``, the
Fourier amplitude of a seeded mode grows as ``d ln|A|/dt* = s`` for ``dphi``, ``s - Gamma/2``
for the solids (and gas) velocity and ``s - Gamma`` for ``dtheta``
(:func:`simulation_growth_rate`). The exact prediction for a simulation is the linear ODE
integrated from the seeded state (:func:`integrate_mode`); it includes the transients and the
drift of ``s`` with ``theta_H``. Compare a run's ``ln(A(t2)/A(t1))/(t2 - t1)`` with the same ratio
of :func:`integrate_mode`'s amplitudes, seeded alike (docs/tfm_theory.md).

Critical sizes
--------------
A mode is unstable when its scaled eigenvalue is positive. The critical wavenumber
(:func:`critical_wavenumbers`) is the largest ``k`` at which the largest real part of a mode
family is zero (the upper edge of the unstable band; 0 when every ``k`` is stable); the critical
size is ``L*_c = 2 pi/k_c`` (the box's first mode ``k = 2 pi/L*``). Late on the HCSt (where the
Stokes thermal drag dominates) the longitudinal modes of GTSH become unstable at every ``k``: the
thermal-drag part of the Dufour-like coefficient makes ``p mu/theta > kappa dp/dphi``, so a dense
region loses heat faster than its pressure rises (``k_c = inf``, ``L*_c = 0``).

Where the clustering threshold is a real eigenvalue through zero (every case checked in
tests/kinetic/test_linear_stability.py), ``w^ = 0`` and ``delta p = 0`` there, so ``det = 0`` gives
``k_c^2 = (phi0 dGamma/dphi p - theta dGamma/dtheta phi0 dp/dphi)
/ ((2/3)(kappa dp/dphi - mu p/theta))``: the gas's inertia, viscosity and drag (the ``w^`` row)
drop out and both gas variants give the same clustering ``L*_c``. The vortex threshold of
``gas="two_fluid"`` is the larger of two branches; at large ``Re_T0`` (weak gas damping
``b_g + nu_g k^2 < Gamma/2``: ``Re_T0`` of 60 and more at ``rho* = 1000``, phi 0.05) the
gas-dominated branch grows relative to ``sqrt(theta_H)`` down to a few ``d`` and below
(docs/tfm_theory.md).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from hcsflow._checks import check_phi, check_positive
from hcsflow.kinetic import gtsh, hcst

GasModel = Literal["two_fluid", "at_rest"]
GAS_MODELS: tuple[str, ...] = ("two_fluid", "at_rest")
Mode = Literal["transverse", "longitudinal"]
Field = Literal["solids_fraction", "temperature", "velocity"]

#: Wavenumber range searched for critical wavenumbers (1/d): sizes from ``2 pi/K_MAX = 0.5 d``
#: to ``2 pi/K_MIN``. Unstable at ``K_MAX``: ``k_c = inf`` (every size unstable, ``L*_c = 0``).
K_MIN, K_MAX = 1e-4, 4.0 * math.pi


@dataclass(frozen=True)
class BaseState:
    """The HCSt at one instant and the rates the linear equations need (module docstring).

    ``theta``: ``T/T0``; ``pressure``, ``dp_dphi`` (at fixed ``theta``), ``shear_viscosity``,
    ``bulk_viscosity``, ``conductivity``, ``dufour``, ``zeta_u`` as in :mod:`hcsflow.kinetic.gtsh`;
    ``cooling`` ``Gamma = zeta_0 + 2 gamma/m``; ``phi_dcooling`` ``phi0 dGamma/dphi``;
    ``theta_dcooling`` ``theta dGamma/dtheta``; ``beta0`` the zero-slip mean drag;
    ``rho_eff``, ``eta_l``, ``beta_eff`` the longitudinal effective inertia, viscosity and drag;
    ``nu_g``, ``b_s``, ``b_g`` the transversal gas terms (``nan``/0 for ``gas="at_rest"``).
    """

    phi: float
    theta: float
    gas: str
    pressure: float
    dp_dphi: float
    shear_viscosity: float
    bulk_viscosity: float
    conductivity: float
    dufour: float
    zeta_u: float
    cooling: float
    phi_dcooling: float
    theta_dcooling: float
    beta0: float
    rho_eff: float
    eta_l: float
    beta_eff: float
    nu_g: float
    b_s: float
    b_g: float


def _check_gas(gas: str) -> None:
    if gas not in GAS_MODELS:
        raise ValueError(f"gas = {gas!r} is not allowed: must be one of {GAS_MODELS}")


def hcst_theta(t_star: ArrayLike, phi: float, params: gtsh.GtshParameters
               ) -> float | NDArray[np.float64]:
    """``theta_H(t*) = T/T0`` of the HCSt (:func:`hcsflow.kinetic.hcst.temperature_ratio`)."""
    return hcst.temperature_ratio(t_star, phi, params.restitution, params.re_t0,
                                    params.rho_star, params.k_form, params.eps_m)


def base_state(phi: float, theta: float, params: gtsh.GtshParameters,
               gas: GasModel = "two_fluid") -> BaseState:
    """The coefficients of the linear equations at ``(phi, theta)`` (zero slip)."""
    _check_gas(gas)
    check_phi(phi)
    check_positive("theta", theta)
    phi, theta = float(phi), float(theta)
    c = gtsh.gtsh_coefficients(phi, theta, params.restitution, params.rho_star, params.re_t0,
                               params.eps_m, params.k_form_code)
    p, eta, lam, kappa, mu, zeta0, zeta_u, drag = c
    e = params.restitution
    chi = float(hcst.chi(phi))
    dchi = (2.5 - phi) / (1.0 - phi) ** 4
    dp_dphi = theta * (1.0 + 4.0 * (1.0 + e) * phi * chi + 2.0 * (1.0 + e) * phi ** 2 * dchi)
    mu_g = params.gas_viscosity
    re_t = params.re_t0 * math.sqrt(theta)
    k_phi = float(hcst.k_coefficient(phi, params.k_form))
    phi_dcooling = (zeta0 * (1.0 + phi * dchi / chi)
                    + 36.0 * mu_g * (gtsh._phi_dr0(phi, params.eps_m, params.k_form_code)
                                     + re_t * gtsh._phi_dk(phi, params.k_form_code)))
    theta_dcooling = 0.5 * zeta0 + 18.0 * mu_g * k_phi * re_t
    beta0 = float(gtsh.mean_drag(phi, 0.0, params))
    if gas == "two_fluid":
        r = phi / (1.0 - phi)
        # the gas stress's viscosity: eps_g mu_g (volume-averaged) or mu_g (MFiX's)
        mu_stress = mu_g * (1.0 - phi) if params.gas_stress == "volume_averaged" else mu_g
        rho_eff = phi + params.gas_density * phi * r
        eta_l = 4.0 / 3.0 * eta + lam + 4.0 / 3.0 * mu_stress * r * r
        beta_eff = beta0 / (1.0 - phi) ** 2
        nu_g = mu_stress / (params.gas_density * (1.0 - phi))
        b_g = beta0 / (params.gas_density * (1.0 - phi))
    else:
        rho_eff, eta_l, beta_eff = phi, 4.0 / 3.0 * eta + lam, beta0
        nu_g, b_g = math.nan, 0.0
    return BaseState(phi=phi, theta=theta, gas=gas, pressure=p, dp_dphi=dp_dphi,
                     shear_viscosity=eta, bulk_viscosity=lam, conductivity=kappa, dufour=mu,
                     zeta_u=zeta_u, cooling=zeta0 + drag, phi_dcooling=phi_dcooling,
                     theta_dcooling=theta_dcooling, beta0=beta0, rho_eff=rho_eff, eta_l=eta_l,
                     beta_eff=beta_eff, nu_g=nu_g, b_s=beta0 / phi, b_g=b_g)


def transverse_matrix(k: float, state: BaseState) -> NDArray[np.float64]:
    """Scaled transversal matrix (module docstring): 2x2 ``(u^, u^_g)``, or 1x1 ``(u^)`` for
    ``gas="at_rest"``; units ``1/t*``."""
    half = 0.5 * state.cooling
    nu = state.shear_viscosity / state.phi
    if state.gas == "at_rest":
        return np.array([[-nu * k * k - state.b_s + half]])
    return np.array([[-nu * k * k - state.b_s + half, state.b_s],
                     [state.b_g, -state.nu_g * k * k - state.b_g + half]])


def longitudinal_matrix(k: float, state: BaseState) -> NDArray[np.float64]:
    """Scaled longitudinal matrix (module docstring) of ``(rho^, T^, w^)``; units ``1/t*``."""
    s = state
    sq = math.sqrt(s.theta)
    return np.array([
        [0.0, 0.0, -k * sq],
        [-(2.0 * k * k * s.dufour / (3.0 * s.theta) + s.phi_dcooling),
         -(2.0 * k * k * s.conductivity / (3.0 * s.phi) + s.theta_dcooling),
         -2.0 * k * (s.pressure + 1.5 * s.phi * s.zeta_u * s.theta) / (3.0 * s.phi * sq)],
        [k * s.phi * s.dp_dphi / (s.rho_eff * sq), k * s.pressure / (s.rho_eff * sq),
         0.5 * s.cooling - (s.eta_l * k * k + s.beta_eff) / s.rho_eff],
    ])


def transverse_eigenvalues(k: ArrayLike, state: BaseState) -> NDArray[np.float64]:
    """Scaled transversal eigenvalues (real, descending) at each ``k``: shape ``(nk, 2)``
    (``(nk, 1)`` for ``gas="at_rest"``); units ``1/t*``."""
    ks = np.atleast_1d(np.asarray(k, dtype=float))
    mats = np.array([transverse_matrix(float(q), state) for q in ks])
    vals = np.linalg.eigvals(mats).real
    return -np.sort(-vals, axis=1)


def longitudinal_eigenvalues(k: ArrayLike, state: BaseState) -> NDArray[np.complex128]:
    """Scaled longitudinal eigenvalues at each ``k``, by descending real part: shape
    ``(nk, 3)``; units ``1/t*``."""
    ks = np.atleast_1d(np.asarray(k, dtype=float))
    mats = np.array([longitudinal_matrix(float(q), state) for q in ks])
    vals = np.linalg.eigvals(mats)
    order = np.argsort(-vals.real, axis=1)
    return np.take_along_axis(vals, order, axis=1)


def _growth(mode: Mode, k: float, state: BaseState) -> float:
    if mode == "transverse":
        return float(transverse_eigenvalues(k, state)[0, 0])
    return float(longitudinal_eigenvalues(k, state)[0, 0].real)


def _upper_crossing(mode: Mode, state: BaseState, k_min: float = K_MIN,
                    k_max: float = K_MAX) -> float:
    """Largest ``k`` in ``[k_min, k_max]`` where the largest growth of ``mode`` changes sign;
    0 if it is negative on the whole range, ``inf`` if it is positive at ``k_max``."""
    ks = np.geomspace(k_min, k_max, 241)
    g = np.array([_growth(mode, float(q), state) for q in ks])
    if g[-1] >= 0.0:
        return math.inf
    pos = np.nonzero(g >= 0.0)[0]
    if pos.size == 0:
        return 0.0
    i = int(pos[-1])
    return float(brentq(lambda q: _growth(mode, q, state), ks[i], ks[i + 1], xtol=1e-12,
                        rtol=1e-10))


@dataclass(frozen=True)
class CriticalWavenumbers:
    """Critical wavenumbers (1/d) of the vortex (transversal) and clustering (longitudinal)
    modes, and the critical sizes ``L*_c = 2 pi/k_c`` (``inf`` when every size is stable, 0
    when every size down to ``2 pi/K_MAX`` is unstable)."""

    vortex: float
    clustering: float

    @property
    def vortex_size(self) -> float:
        return 2.0 * math.pi / self.vortex if self.vortex > 0 else math.inf

    @property
    def clustering_size(self) -> float:
        return 2.0 * math.pi / self.clustering if self.clustering > 0 else math.inf


def _theta_of(phi: float, params: gtsh.GtshParameters, theta: float | None,
              t_star: float | None) -> float:
    if (theta is None) == (t_star is None):
        raise ValueError("give exactly one of theta (T/T0) and t_star")
    if theta is None:
        return float(hcst_theta(float(t_star), phi, params))  # type: ignore[arg-type]
    return float(theta)


def critical_wavenumbers(phi: float, params: gtsh.GtshParameters, *, theta: float | None = None,
                         t_star: float | None = None, gas: GasModel = "two_fluid"
                         ) -> CriticalWavenumbers:
    """Critical wavenumbers at the HCSt state ``theta`` (or at time ``t_star`` of the HCSt)."""
    st = base_state(phi, _theta_of(phi, params, theta, t_star), params, gas)
    return CriticalWavenumbers(vortex=_upper_crossing("transverse", st),
                               clustering=_upper_crossing("longitudinal", st))


def critical_sizes(phi: float, params: gtsh.GtshParameters, *, theta: float | None = None,
                   t_star: float | None = None, gas: GasModel = "two_fluid"
                   ) -> tuple[float, float]:
    """``(L*_c vortex, L*_c clustering)`` at ``theta`` or ``t_star`` (in ``d``)."""
    kc = critical_wavenumbers(phi, params, theta=theta, t_star=t_star, gas=gas)
    return kc.vortex_size, kc.clustering_size


def scaled_growth_rate(k: float, t_star: float, phi: float, params: gtsh.GtshParameters,
                       mode: Mode = "transverse", gas: GasModel = "two_fluid") -> float:
    """Largest real part of the scaled eigenvalues of ``mode`` at ``k`` and HCSt time ``t*``
    (``1/t*``); positive: the mode grows relative to the HCSt."""
    st = base_state(phi, float(hcst_theta(t_star, phi, params)), params, gas)
    return _growth(mode, float(k), st)


def simulation_growth_rate(k: float, t_star: float, phi: float, params: gtsh.GtshParameters,
                           mode: Mode = "transverse", field: Field = "velocity",
                           gas: GasModel = "two_fluid") -> float:
    """Quasi-static growth rate ``d ln|A_k|/dt*`` of the physical Fourier amplitude of ``field``
    in the dominant ``mode`` at ``k`` and HCSt time ``t*``: ``s`` for ``dphi``, ``s - Gamma/2``
    for the velocity, ``s - Gamma`` for ``dtheta`` (``s`` the scaled eigenvalue); the
    transversal mode has only ``field="velocity"``. The exact history is
    :func:`integrate_mode`."""
    theta = float(hcst_theta(t_star, phi, params))
    st = base_state(phi, theta, params, gas)
    s = _growth(mode, float(k), st)
    if mode == "transverse":
        if field != "velocity":
            raise ValueError("a transversal mode has only field='velocity'")
        return s - 0.5 * st.cooling
    shift = {"solids_fraction": 0.0, "velocity": 0.5, "temperature": 1.0}
    if field not in shift:
        raise ValueError(f"field = {field!r} is not allowed: must be one of {tuple(shift)}")
    return s - shift[field] * st.cooling


def integrated_growth(k: float, t_end: float, phi: float, params: gtsh.GtshParameters,
                      mode: Mode = "transverse", gas: GasModel = "two_fluid",
                      n_times: int = 400) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(t*, int_0^t* s dt')``: the quasi-static growth exponent of the scaled dominant
    eigenvalue ``s(k, t*)`` (trapezoidal on ``n_times`` points from 0 to ``t_end``)."""
    t = np.linspace(0.0, float(t_end), int(n_times))
    s = np.array([scaled_growth_rate(k, float(x), phi, params, mode, gas) for x in t])
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (s[1:] + s[:-1]) * np.diff(t))])
    return t, cum


def first_unstable_time(box_length: float, phi: float, params: gtsh.GtshParameters,
                        mode: Mode = "transverse", t_max: float = 1e4,
                        gas: GasModel = "two_fluid") -> float:
    """First HCSt time ``t*`` at which the box's first mode ``k = 2 pi/L*`` of ``mode`` has a
    positive scaled growth rate; ``nan`` if none up to ``t_max`` (0 if unstable at once).

    The scan (200 log-spaced times from ``1e-2`` to ``t_max``, then a root bracket) stops where
    ``theta_H(t*)`` underflows to 0 (``B t* > ~1400``, e.g. ``Re_T0 = 1`` and ``t* ~ 1e4``): no
    linear state exists there, and ``nan`` is returned as for no onset up to ``t_max``."""
    check_positive("box_length", box_length)
    check_positive("t_max", t_max)
    if t_max <= 1e-2:
        raise ValueError(f"t_max = {t_max!r} is out of range: must be > 1e-2")
    k = 2.0 * math.pi / float(box_length)

    def g(t: float) -> float:
        return scaled_growth_rate(k, t, phi, params, mode, gas)

    if g(0.0) > 0.0:
        return 0.0
    ts = np.concatenate([[0.0], np.geomspace(1e-2, t_max, 200)])
    prev = 0.0
    for t in ts[1:]:
        with np.errstate(over="ignore"):  # exp(B t*/2) overflows where theta_H underflows
            alive = float(hcst_theta(float(t), phi, params)) > 0.0
        if not alive:
            break
        if g(float(t)) > 0.0:
            return float(brentq(g, prev, float(t), xtol=1e-8, rtol=1e-10))
        prev = float(t)
    return math.nan


def longitudinal_seed(k: float, phi: float, params: gtsh.GtshParameters, t_star: float = 0.0,
                      amplitude: float = 1e-3, gas: GasModel = "two_fluid"
                      ) -> tuple[float, float, float]:
    """Physical amplitudes ``(dphi, dtheta, i k.du/k)`` of the dominant longitudinal eigenvector
    at ``k`` and HCSt time ``t*``, scaled to ``dphi = amplitude``: the seed of a simulation that
    measures the clustering (heat) mode's rate. With ``dphi(x) = amplitude cos(k x)`` the
    seed is ``dtheta(x) = dtheta cos(k x)`` and the solids velocity along ``k``
    ``u(x) = (i k.du/k) sin(k x)`` (gas velocity ``-phi u/(1 - phi)``). ValueError when the
    dominant eigenvalue is complex (a sound mode) or the eigenvector has no density part."""
    theta = float(hcst_theta(t_star, phi, params))
    st = base_state(phi, theta, params, gas)
    vals, vecs = np.linalg.eig(longitudinal_matrix(float(k), st))
    i = int(np.argmax(vals.real))
    if abs(vals[i].imag) > 1e-12 * max(1.0, abs(vals[i].real)):
        raise ValueError(f"the dominant longitudinal mode at k = {k:g} is oscillatory "
                         f"(eigenvalue {complex(vals[i]):.3g}): no single seed")
    v = vecs[:, i].real
    if abs(v[0]) < 1e-12 * float(np.max(np.abs(v))):
        raise ValueError("the dominant longitudinal eigenvector has no density part")
    v = v / v[0] * amplitude / phi  # rho^ = dphi/phi
    return float(v[0] * phi), float(v[1] * theta), float(v[2] * math.sqrt(theta))


@dataclass(frozen=True)
class ModeHistory:
    """A linear mode integrated along the HCSt (:func:`integrate_mode`).

    ``t_star``; ``theta_hcst``; ``amplitudes``: physical Fourier amplitudes by field
    (transverse: ``velocity`` (solids), ``gas_velocity``; longitudinal: ``solids_fraction``
    ``dphi``, ``temperature`` ``dtheta``, ``velocity`` ``i k.du/k``); ``rates``: their exact
    ``d ln|A|/dt*`` from the linear equations at each time."""

    mode: str
    k: float
    t_star: NDArray[np.float64]
    theta_hcst: NDArray[np.float64]
    amplitudes: dict[str, NDArray[np.float64]]
    rates: dict[str, NDArray[np.float64]]

    def mean_rate(self, field: str, t1: float, t2: float) -> float:
        """``ln(A(t2)/A(t1))/(t2 - t1)`` of ``field`` (interpolated in ``ln|A|``): what to
        compare with a simulation's rate over ``[t1, t2]``."""
        la = np.log(np.abs(self.amplitudes[field]))
        a1, a2 = np.interp([t1, t2], self.t_star, la)
        return float((a2 - a1) / (t2 - t1))


def integrate_mode(k: float, t_end: float, phi: float, params: gtsh.GtshParameters,
                   mode: Mode = "transverse", initial: Sequence[float] | None = None,
                   gas: GasModel = "two_fluid", t_eval: ArrayLike | None = None,
                   t_start: float = 0.0) -> ModeHistory:
    """Integrate the linear equations of one Fourier mode along the HCSt from ``t_start``.

    ``initial``: physical amplitudes at ``t_start``: transverse ``(u, u_g)`` (default
    ``(1, 1)``; ``(u,)`` for ``gas="at_rest"``), longitudinal ``(dphi, dtheta, i k.du/k)``
    (default ``(1e-3, 0, 0)``). Solved in the scaled variables (RK45, rtol 1e-9).
    """
    check_positive("k", k)
    transverse = mode == "transverse"
    if mode not in ("transverse", "longitudinal"):
        raise ValueError(f"mode = {mode!r} is not allowed: must be 'transverse' or "
                         "'longitudinal'")
    if t_eval is None:
        t_eval = np.linspace(t_start, t_end, 201)
    t_eval = np.asarray(t_eval, dtype=float)
    th0 = float(hcst_theta(t_start, phi, params))
    if transverse:
        n_var = 1 if gas == "at_rest" else 2
        x0 = np.asarray(initial if initial is not None else (1.0,) * n_var, dtype=float)
        if x0.size != n_var:
            raise ValueError(f"initial must have {n_var} values for this mode")
        y0 = x0 / math.sqrt(th0)
    else:
        x0 = np.asarray(initial if initial is not None else (1e-3, 0.0, 0.0), dtype=float)
        if x0.size != 3:
            raise ValueError("initial must have 3 values (dphi, dtheta, i k.du/k)")
        y0 = np.array([x0[0] / phi, x0[1] / th0, x0[2] / math.sqrt(th0)])

    def matrix(t: float) -> tuple[NDArray[np.float64], BaseState]:
        st = base_state(phi, float(hcst_theta(max(t, 0.0), phi, params)), params, gas)
        return (transverse_matrix(k, st) if transverse else longitudinal_matrix(k, st)), st

    sol = solve_ivp(lambda t, y: matrix(t)[0] @ y, (t_start, float(t_end)), y0, t_eval=t_eval,
                    method="RK45", rtol=1e-9, atol=1e-14 * max(1.0, float(np.max(np.abs(y0)))))
    if not sol.success:
        raise RuntimeError(f"integration failed: {sol.message}")
    th = np.asarray(hcst_theta(sol.t, phi, params), dtype=float)
    sq = np.sqrt(th)
    amps: dict[str, NDArray[np.float64]] = {}
    rates: dict[str, NDArray[np.float64]] = {}
    dy = np.empty_like(sol.y)
    gam = np.empty(sol.t.size)
    for j, t in enumerate(sol.t):
        m, st = matrix(float(t))
        dy[:, j] = m @ sol.y[:, j]
        gam[j] = st.cooling
    with np.errstate(divide="ignore", invalid="ignore"):
        if transverse:
            names = ("velocity", "gas_velocity")[: sol.y.shape[0]]
            for i, name in enumerate(names):
                amps[name] = sol.y[i] * sq
                rates[name] = dy[i] / sol.y[i] - 0.5 * gam
        else:
            amps["solids_fraction"] = sol.y[0] * phi
            amps["temperature"] = sol.y[1] * th
            amps["velocity"] = sol.y[2] * sq
            rates["solids_fraction"] = dy[0] / sol.y[0]
            rates["temperature"] = dy[1] / sol.y[1] - gam
            rates["velocity"] = dy[2] / sol.y[2] - 0.5 * gam
    return ModeHistory(mode=mode, k=float(k), t_star=sol.t, theta_hcst=th, amplitudes=amps,
                       rates=rates)


def critical_size_table(phis: Sequence[float], params: gtsh.GtshParameters, t_star: float,
                        gas: GasModel = "two_fluid") -> dict[str, NDArray[np.float64]]:
    """``phi``, ``L_c_vortex``, ``L_c_clustering`` at HCSt time ``t_star`` for each phi."""
    out = {"phi": np.asarray(phis, dtype=float), "L_c_vortex": np.empty(len(phis)),
           "L_c_clustering": np.empty(len(phis))}
    for i, p in enumerate(phis):
        out["L_c_vortex"][i], out["L_c_clustering"][i] = critical_sizes(
            float(p), params, t_star=t_star, gas=gas)
    return out
