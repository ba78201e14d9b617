"""Linear stability of the HCSt with GTSH (:mod:`hcsflow.kinetic.linear_stability`).

Every physics assertion is against a value computed here independently of the module:

- granular limit (gas switched off by ``rho* = 1e12``, ``Re_T0 = 1``: ``mu_g = 1e-12``, so the
  drag ``beta0/phi ~ 2e-11`` and the thermal drag ``~4e-11`` per ``t*`` are 1e-6 or less of the
  collisional cooling rate in every case below, while the gas's own shear mode is damped at
  ``18 phi F/Re_T0 >= 0.04`` per ``t*``, far above ``Gamma/2``):

  * dilute, quasi-elastic: the classical closed forms from Haff's cooling rate
    ``zeta = omega (1 - e^2)/3`` (Enskog collision frequency ``omega = 24 phi sqrt(theta/pi)``)
    and the elastic Chapman-Enskog coefficients ``eta0 = (5/16) sqrt(m T/pi)/d^2``,
    ``kappa0 = (15/4) eta0``: ``k_perp^2 = zeta phi/(2 eta0)``, ``k_par^2 = 3 zeta phi/(4 kappa0)``
    (so ``k_par/k_perp = sqrt(2/5)``);
  * dense: Garzó's (Phys. Rev. E 72, 021106, 2005) critical wavenumbers, i.e. the zero of the
    transversal eigenvalue ``k_perp^2 = zeta phi/(2 eta)`` and of the longitudinal determinant
    (``w = 0``, ``delta p = 0``), evaluated with the Garzó-Dufty (1999) Enskog coefficients that
    paper uses, written independently in :func:`tests.kinetic.test_gtsh.gd99`, their derivatives by
    central differences. We found no table of published numbers (Garzó 2005 and Mitrano et al.
    2011 give them as figures), so these are the published closed forms, evaluated here;

- gas-solid: hand-written 2x2 eigenvalues with the Beetstra drag of the physics reference, the
  determinant root with derivatives by central differences, exact exponentials for a frozen
  base state, and a quadrature of the physical decay rate along the HCSt.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.linalg import expm

from hcsflow.kinetic import gtsh, hcst
from hcsflow.kinetic import linear_stability as ls
from tests.kinetic.test_gtsh import gd99

#: Gas switched off (module docstring).
GRANULAR = {"rho_star": 1e12, "re_t0": 1.0}
#: The paper's gas: rho* = 1000, Re_T0 = 5.
PAPER = {"rho_star": 1000.0, "re_t0": 5.0}


def params(e: float, rho_star: float, re_t0: float,
           gas_stress: str = "volume_averaged") -> gtsh.GtshParameters:
    return gtsh.GtshParameters(e, rho_star, re_t0, gas_stress=gas_stress)


def x_d_dx(f, x: float, h: float = 1e-5) -> float:
    """``x df/dx`` by a central difference (relative step ``h``)."""
    return (f(x * (1.0 + h)) - f(x * (1.0 - h))) / (2.0 * h)


def heat_mode_k2(p: float, p_phi: float, phi_dg: float, theta_dg: float, kappa: float,
                 mu: float, phi: float, theta: float) -> float:
    """``k^2`` of the longitudinal zero eigenvalue: with ``w = 0`` continuity holds, the momentum
    balance gives ``delta p = p_phi dphi + (p/theta) dtheta = 0``, and the energy balance
    ``(2 k^2/3)(kappa dtheta/phi + mu dphi/phi) + (phi Gamma_phi dphi/phi + theta Gamma_theta
    dtheta/theta) = 0`` (scaled); eliminating ``dtheta``."""
    return (phi_dg * p - theta_dg * phi * p_phi) / (2.0 / 3.0 * (kappa * p_phi - mu * p / theta))


def garzo05(phi: float, e: float, sonine: str = "gd99", theta: float = 1.0) -> tuple[float, float]:
    """Garzó (2005) ``(k_perp, k_par)`` (1/d) with GD99 coefficients (``sonine="gtsh"``: with
    GTSH's two collision frequencies, :func:`tests.kinetic.test_gtsh.gd99`)."""
    c = gd99(phi, e, theta, sonine)
    phi_dg = x_d_dx(lambda x: gd99(x, e, theta, sonine)["cooling_rate"], phi)
    theta_dg = x_d_dx(lambda x: gd99(phi, e, x, sonine)["cooling_rate"], theta)
    p_phi = x_d_dx(lambda x: gd99(x, e, theta, sonine)["pressure"], phi) / phi
    k_perp = math.sqrt(c["cooling_rate"] * phi / (2.0 * c["shear_viscosity"]))
    k_par = math.sqrt(heat_mode_k2(c["pressure"], p_phi, phi_dg, theta_dg, c["conductivity"],
                                   c["dufour"], phi, theta))
    return k_perp, k_par


def gtsh_closed_forms(phi: float, theta: float, prm: gtsh.GtshParameters) -> tuple[float, float]:
    """``(k_perp, k_par)`` of the at-rest gas limit from :func:`hcsflow.kinetic.gtsh.coefficients`
    (the
    heat mode with the thermal drag in ``Gamma``; ``k_perp`` only where the drag is negligible)."""
    def coef(ph: float, th: float) -> dict[str, float]:
        return {k: float(v) for k, v in gtsh.coefficients(ph, th, prm).as_dict().items()}

    def cooling(ph: float, th: float) -> float:
        c = coef(ph, th)
        return c["cooling_rate"] + c["thermal_drag_rate"]

    c = coef(phi, theta)
    p_phi = x_d_dx(lambda x: coef(x, theta)["pressure"], phi) / phi
    k2 = heat_mode_k2(c["pressure"], p_phi, x_d_dx(lambda x: cooling(x, theta), phi),
                      x_d_dx(lambda x: cooling(phi, x), theta), c["conductivity"], c["dufour"],
                      phi, theta)
    k_perp = math.sqrt(cooling(phi, theta) * phi / (2.0 * c["shear_viscosity"]))
    return k_perp, (math.sqrt(k2) if k2 > 0 else math.nan)


# --- (a) granular limit ---------------------------------------------------------------------

@pytest.mark.parametrize("gas", ls.GAS_MODELS)
def test_dilute_quasi_elastic_granular_limit_is_the_classical_closed_form(gas):
    """phi = 0.002, e = 0.99: measured k_perp -0.10%, k_par -0.19% (the O(phi chi) and
    O(1 - e) corrections of the Enskog coefficients); tolerance 1%."""
    phi, e, theta = 0.002, 0.99, 1.0
    kc = ls.critical_wavenumbers(phi, params(e, **GRANULAR), theta=theta, gas=gas)
    omega = 24.0 * phi * math.sqrt(theta / math.pi)
    zeta = omega * (1.0 - e * e) / 3.0
    eta0 = 5.0 / 96.0 * math.sqrt(math.pi * theta)
    kappa0 = 15.0 / 4.0 * eta0
    assert kc.vortex == pytest.approx(math.sqrt(zeta * phi / (2.0 * eta0)), rel=1e-2)
    assert kc.clustering == pytest.approx(math.sqrt(3.0 * zeta * phi / (4.0 * kappa0)), rel=1e-2)
    # L*_c = 2 pi/k_c: 4509 d and 7135 d here; their ratio sqrt(5/2) (measured 1.5826)
    vortex, clustering = ls.critical_sizes(phi, params(e, **GRANULAR), theta=theta, gas=gas)
    assert vortex == pytest.approx(2.0 * math.pi / kc.vortex, rel=1e-12)
    assert clustering / vortex == pytest.approx(math.sqrt(2.5), rel=1e-2)


@pytest.mark.parametrize("e", (0.9, 0.8, 0.7))
@pytest.mark.parametrize("phi", (0.05, 0.2, 0.4))
def test_granular_limit_is_garzo_2005(phi, e):
    """Against Garzó (2005) with GD99 coefficients: measured |dk/k| <= 0.35% (vortex) and 1.1%
    (clustering) over e 0.7-0.95, phi 0.05-0.4 (GTSH's nu_eta, nu_kappa differ from GD99's in
    their a2 terms; e.g. e 0.9, phi 0.2: L*_c 15.52 and 30.53 against 15.48 and 30.26);
    tolerances 0.5% and 1.5%. With GTSH's collision frequencies the closed forms agree to
    round-off (1e-6: the central differences)."""
    prm = params(e, **GRANULAR)
    kc = ls.critical_wavenumbers(phi, prm, theta=1.0)
    k_perp, k_par = garzo05(phi, e)
    assert kc.vortex == pytest.approx(k_perp, rel=5e-3)
    assert kc.clustering == pytest.approx(k_par, rel=1.5e-2)
    k_perp, k_par = garzo05(phi, e, sonine="gtsh")
    assert kc.vortex == pytest.approx(k_perp, rel=1e-6)
    assert kc.clustering == pytest.approx(k_par, rel=1e-6)
    # without gas the scaled problem is steady: L*_c is the same at any theta (Haff scaling)
    late = ls.critical_wavenumbers(phi, prm, theta=1e-4, gas="at_rest")
    assert late.vortex == pytest.approx(kc.vortex, rel=1e-6)
    assert late.clustering == pytest.approx(kc.clustering, rel=1e-6)


# --- clustering threshold of the gas-solid HCSt: the heat mode's zero -------------------------

@pytest.mark.parametrize(("phi", "e", "t_star"), [(0.1, 0.9, 0.0), (0.2, 0.8, 0.0),
                                                   (0.2, 0.9, 50.0), (0.1, 0.9, 200.0)])
def test_clustering_threshold_is_the_determinant_root_for_both_gas_variants(phi, e, t_star):
    """Re_T0 5, rho* 1000: the clustering k_c is the determinant root (with the thermal drag's
    derivatives, by central differences), for both gas variants (they differ only in the w row,
    which drops out at w = 0); measured agreement 1e-9, tolerance 1e-6."""
    prm = params(e, **PAPER)
    theta = float(hcst.temperature_ratio(t_star, phi, e, PAPER["re_t0"], PAPER["rho_star"]))
    _, k_par = gtsh_closed_forms(phi, theta, prm)
    for gas in ls.GAS_MODELS:
        kc = ls.critical_wavenumbers(phi, prm, t_star=t_star, gas=gas)
        assert kc.clustering == pytest.approx(k_par, rel=1e-6), gas


def test_late_clustering_unstable_at_every_size_where_heat_loss_beats_pressure():
    """phi 0.3, e 0.9, t* 200 (theta_H 6.0e-7): kappa dp/dphi < mu p/theta (measured
    -1.2e-8 against numerator +3.9e-8: no real root), and L*_c = 0 (every size down to
    2 pi/K_MAX = 0.5 d unstable); at t* = 0 the same balance is positive (8.9) and L*_c = 22.4."""
    prm = params(0.9, **PAPER)
    for t_star, all_unstable in ((0.0, False), (200.0, True)):
        theta = float(ls.hcst_theta(t_star, 0.3, prm))
        c = {k: float(v) for k, v in gtsh.coefficients(0.3, theta, prm).as_dict().items()}
        p_phi = x_d_dx(lambda x, th=theta: float(gtsh.coefficients(x, th, prm).pressure),
                       0.3) / 0.3
        balance = c["conductivity"] * p_phi - c["dufour"] * c["pressure"] / theta
        _, clustering = ls.critical_sizes(0.3, prm, t_star=t_star)
        assert (balance < 0.0) == all_unstable
        assert (clustering == 0.0) == all_unstable


# --- (b) transverse eigenvalues --------------------------------------------------------------

def beetstra_stokes_beta(phi: float, mu_g: float) -> float:
    """``beta0 = 18 mu_g (1-phi) phi F(phi, 0)``, ``F = 10 phi/(1-phi)^2 + (1-phi)^2 (1 + 1.5
    sqrt(phi))`` (physics reference, Beetstra 2007 at Re = 0)."""
    f = 10.0 * phi / (1.0 - phi) ** 2 + (1.0 - phi) ** 2 * (1.0 + 1.5 * math.sqrt(phi))
    return 18.0 * mu_g * (1.0 - phi) * phi * f


@pytest.mark.parametrize("gas_stress", gtsh.GAS_STRESSES)
@pytest.mark.parametrize("theta", (1.0, 1e-3))
def test_transverse_eigenvalues_are_the_2x2_formula(theta, gas_stress):
    """``lambda = (a + d)/2 +- sqrt(((a - d)/2)^2 + b c)`` with
    ``a = Gamma/2 - eta k^2/phi - beta0/phi``, ``b = beta0/phi``, ``c = beta0 rho*/(1-phi)``,
    ``d = Gamma/2 - nu_g rho* k^2 - beta0 rho*/(1-phi)``; ``at_rest``: ``a``. The gas momentum
    per unit volume is ``(1-phi) rho_g du_g/dt = div((1-phi) tau_g) + ...`` (volume-averaged),
    so ``nu_g = mu_g``; without the ``(1-phi)`` in the stress (MFiX) ``nu_g = mu_g/(1-phi)``.
    Tolerance 1e-10 (round-off)."""
    phi, e = 0.2, 0.9
    prm = params(e, **PAPER, gas_stress=gas_stress)
    nu_g = (1.0 / (PAPER["rho_star"] * PAPER["re_t0"])) * (
        1.0 if gas_stress == "volume_averaged" else 1.0 / (1.0 - phi))
    mu_g = 1.0 / (PAPER["rho_star"] * PAPER["re_t0"])
    rho_star = PAPER["rho_star"]
    c = gtsh.coefficients(phi, theta, prm)
    gamma = float(c.cooling_rate + c.thermal_drag_rate)
    eta = float(c.shear_viscosity)
    beta0 = beetstra_stokes_beta(phi, mu_g)
    st = ls.base_state(phi, theta, prm)
    st_rest = ls.base_state(phi, theta, prm, gas="at_rest")
    ks = np.array([0.05, 0.5, 2.0])
    got = ls.transverse_eigenvalues(ks, st)
    got_rest = ls.transverse_eigenvalues(ks, st_rest)
    assert got.shape == (3, 2) and got_rest.shape == (3, 1)
    for i, k in enumerate(ks):
        a = gamma / 2.0 - eta * k * k / phi - beta0 / phi
        b = beta0 / phi
        cc = beta0 * rho_star / (1.0 - phi)
        d = gamma / 2.0 - nu_g * rho_star * k * k - cc
        root = math.sqrt(((a - d) / 2.0) ** 2 + b * cc)
        scale = max(abs(a), abs(d))
        assert got[i, 0] == pytest.approx((a + d) / 2.0 + root, abs=1e-10 * scale)
        assert got[i, 1] == pytest.approx((a + d) / 2.0 - root, abs=1e-10 * scale)
        assert got_rest[i, 0] == pytest.approx(a, abs=1e-10 * scale)


@pytest.mark.parametrize("gas_stress", gtsh.GAS_STRESSES)
@pytest.mark.parametrize("gas", ls.GAS_MODELS)
def test_longitudinal_matrix_is_the_linearised_balances(gas, gas_stress):
    """The 3x3 matrix from the balances of :mod:`hcsflow.kinetic.gtsh` in physical variables
    ``(dphi, dtheta, W = i k.du/k)``, linearised here (``Gamma_phi``, ``Gamma_theta``, ``p_phi`` by
    central differences), then scaled, ``S M S^-1 + diag(0, Gamma, Gamma/2)`` with
    ``S = diag(1/phi, 1/theta, 1/sqrt(theta))``:

    - ``d dphi/dt = -phi k W``;
    - ``(3/2) phi d dtheta/dt = -k^2 (kappa dtheta + mu dphi) - (p + (3/2) phi theta zeta_U) k W
      - (3/2) phi (Gamma dtheta + theta (Gamma_phi dphi + Gamma_theta dtheta))`` (the
      ``dphi theta Gamma`` of the inertia and of the loss cancel);
    - ``rho_eff dW/dt = k (p_phi dphi + (p/theta) dtheta) - (eta_L k^2 + beta_eff) W``. Two-fluid:
      mixture continuity ``u_g = -r u``, ``r = phi/(1-phi)``; the gas momentum gives
      ``grad p_g``, and ``-phi grad p_g`` in the solids' adds ``r/rho*`` of inertia per ``phi``,
      ``(4/3) mu_g r^2`` of viscosity and the drag ``beta0 (1 + r)^2``; at rest: ``rho_eff = phi``,
      ``eta_L = (4/3) eta + lambda``, ``beta0``. With the volume-averaged gas stress
      ``div((1-phi) tau_g)`` the gas viscous term is ``(1-phi) (4/3) mu_g k^2 w_g``, and the
      viscosity it adds to the solids is ``(4/3) (1-phi) mu_g r^2``.

    Tolerance 1e-6 of each entry (the differences; measured 1e-9)."""
    phi, e, theta = 0.25, 0.8, 0.02
    prm = params(e, **PAPER, gas_stress=gas_stress)
    mu_g, rho_star = 1.0 / (PAPER["rho_star"] * PAPER["re_t0"]), PAPER["rho_star"]
    mu_stress = mu_g * (1.0 - phi) if gas_stress == "volume_averaged" else mu_g

    def coef(ph: float, th: float) -> dict[str, float]:
        return {k: float(v) for k, v in gtsh.coefficients(ph, th, prm).as_dict().items()}

    def cooling(ph: float, th: float) -> float:
        c = coef(ph, th)
        return c["cooling_rate"] + c["thermal_drag_rate"]

    c = coef(phi, theta)
    gam = cooling(phi, theta)
    g_phi = x_d_dx(lambda x: cooling(x, theta), phi) / phi
    g_theta = x_d_dx(lambda x: cooling(phi, x), theta) / theta
    p_phi = x_d_dx(lambda x: coef(x, theta)["pressure"], phi) / phi
    p, kappa, mu = c["pressure"], c["conductivity"], c["dufour"]
    beta0 = beetstra_stokes_beta(phi, mu_g)
    r = phi / (1.0 - phi)
    if gas == "two_fluid":
        rho_eff = phi + phi * r / rho_star
        eta_l = (4.0 / 3.0 * c["shear_viscosity"] + c["bulk_viscosity"]
                 + 4.0 / 3.0 * mu_stress * r * r)
        beta_eff = beta0 * (1.0 + r) ** 2
    else:
        rho_eff, beta_eff = phi, beta0
        eta_l = 4.0 / 3.0 * c["shear_viscosity"] + c["bulk_viscosity"]
    st = ls.base_state(phi, theta, prm, gas)
    scale = np.diag([1.0 / phi, 1.0 / theta, 1.0 / math.sqrt(theta)])
    for k in (0.1, 1.0, 3.0):
        e_rows = 2.0 / (3.0 * phi)
        m_phys = np.array([
            [0.0, 0.0, -phi * k],
            [-e_rows * (k * k * mu + 1.5 * phi * theta * g_phi),
             -e_rows * (k * k * kappa + 1.5 * phi * (gam + theta * g_theta)),
             -e_rows * (p + 1.5 * phi * theta * c["cooling_divergence"]) * k],
            [k * p_phi / rho_eff, k * p / (theta * rho_eff), -(eta_l * k * k + beta_eff) / rho_eff],
        ])
        expected = scale @ m_phys @ np.linalg.inv(scale) + np.diag([0.0, gam, 0.5 * gam])
        got = ls.longitudinal_matrix(k, st)
        np.testing.assert_allclose(got, expected, rtol=1e-6, atol=1e-14 * np.abs(expected).max())


def test_base_state_cooling_is_the_hcst_decay_rate():
    """``Gamma = -d ln theta_H/dt*`` of the closed form (central difference; tolerance 1e-6)."""
    phi, prm = 0.2, params(0.9, **PAPER)
    for t in (0.0, 30.0, 200.0):
        h = 1e-4 * max(t, 1.0)
        lo, hi = max(t - h, 0.0), t + h
        rate = -(math.log(float(ls.hcst_theta(hi, phi, prm)))
                 - math.log(float(ls.hcst_theta(lo, phi, prm)))) / (hi - lo)
        st = ls.base_state(phi, float(ls.hcst_theta(t, phi, prm)), prm)
        assert st.cooling == pytest.approx(rate, rel=1e-6 if t > 0 else 1e-4)


# --- (c) integrate_mode ------------------------------------------------------------------------

@pytest.fixture()
def frozen(monkeypatch):
    """Freeze the HCSt at ``theta_H = 0.05`` in the module (the linear problem becomes
    autonomous, with the solution ``expm(M t) y0``)."""
    theta0 = 0.05

    def hcst_theta(t_star, phi, prm):
        return np.full(np.shape(t_star), theta0) if np.ndim(t_star) else theta0

    monkeypatch.setattr(ls, "hcst_theta", hcst_theta)
    return theta0


def test_integrate_mode_frozen_transverse_is_the_matrix_exponential(frozen):
    phi, k, prm = 0.2, 0.4, params(0.9, **PAPER)
    st = ls.base_state(phi, frozen, prm)
    m = ls.transverse_matrix(k, st)
    t = np.linspace(0.0, 20.0, 11)
    hist = ls.integrate_mode(k, 20.0, phi, prm, initial=(1.0, -0.4), t_eval=t)
    y0 = np.array([1.0, -0.4]) / math.sqrt(frozen)
    for j, tj in enumerate(t):
        y = expm(m * tj) @ y0 * math.sqrt(frozen)
        assert hist.amplitudes["velocity"][j] == pytest.approx(y[0], rel=1e-6)
        assert hist.amplitudes["gas_velocity"][j] == pytest.approx(y[1], rel=1e-6)
    # late on the dominant mode: the physical rate is s - Gamma/2 (simulation_growth_rate)
    s = ls.transverse_eigenvalues(k, st)[0, 0]
    assert hist.rates["velocity"][-1] == pytest.approx(s - 0.5 * st.cooling, rel=1e-3)
    assert ls.simulation_growth_rate(k, 20.0, phi, prm) == pytest.approx(
        s - 0.5 * st.cooling, rel=1e-12)


def test_integrate_mode_frozen_seeded_longitudinal_grows_as_exp_st(frozen):
    """phi 0.3, e 0.8, k = 2 pi/24 (dominant eigenvalue real, s = 0.050 per t* here)."""
    phi, k, prm = 0.3, 2.0 * math.pi / 24.0, params(0.8, **PAPER)
    st = ls.base_state(phi, frozen, prm)
    s = float(ls.longitudinal_eigenvalues(k, st)[0, 0].real)
    seed = ls.longitudinal_seed(k, phi, prm)
    t = np.linspace(0.0, 10.0, 6)
    hist = ls.integrate_mode(k, 10.0, phi, prm, mode="longitudinal", initial=seed, t_eval=t)
    shift = {"solids_fraction": 0.0, "velocity": 0.5, "temperature": 1.0}
    for i, name in enumerate(("solids_fraction", "temperature", "velocity")):
        np.testing.assert_allclose(hist.amplitudes[name], seed[i] * np.exp(s * t), rtol=1e-6)
        # the rates are those of the physical HCSt, where theta_H decays at Gamma
        np.testing.assert_allclose(hist.rates[name], s - shift[name] * st.cooling, rtol=1e-6)
        assert ls.simulation_growth_rate(k, 5.0, phi, prm, "longitudinal", name) == \
            pytest.approx(s - shift[name] * st.cooling, rel=1e-12)
    assert hist.mean_rate("solids_fraction", 2.0, 8.0) == pytest.approx(s, rel=1e-6)


def test_integrate_mode_along_the_hcst_is_the_physical_decay_quadrature():
    """``gas="at_rest"`` transversal: ``du/dt* = -(eta(phi, theta_H)/phi k^2 + beta0/phi) u``
    physically, so ``u(t) = exp(-int_0^t (...))``: a quadrature with the HCSt closed form and
    the Beetstra drag (tolerance 1e-6; RK45 at rtol 1e-9)."""
    phi, e, k = 0.2, 0.9, 0.5
    prm = params(e, **PAPER)
    mu_g = 1.0 / (PAPER["rho_star"] * PAPER["re_t0"])
    beta0 = beetstra_stokes_beta(phi, mu_g)

    def rate(t: float) -> float:
        theta = float(hcst.temperature_ratio(t, phi, e, PAPER["re_t0"], PAPER["rho_star"]))
        eta = float(gtsh.coefficients(phi, theta, prm).shear_viscosity)
        return eta / phi * k * k + beta0 / phi

    t = np.linspace(0.0, 60.0, 7)
    hist = ls.integrate_mode(k, 60.0, phi, prm, gas="at_rest", initial=(0.7,), t_eval=t)
    expected = [0.7 * math.exp(-quad(rate, 0.0, tj, epsabs=0.0, epsrel=1e-11)[0]) for tj in t]
    np.testing.assert_allclose(hist.amplitudes["velocity"], expected, rtol=1e-6)
    np.testing.assert_allclose(hist.theta_hcst, hcst.temperature_ratio(
        t, phi, e, PAPER["re_t0"], PAPER["rho_star"]), rtol=1e-12)
    np.testing.assert_allclose(hist.rates["velocity"], [-rate(x) for x in t], rtol=1e-6)


# --- (d) longitudinal_seed ---------------------------------------------------------------------

@pytest.mark.parametrize("t_star", (0.0, 20.0))
def test_longitudinal_seed_is_the_dominant_eigenvector(t_star):
    phi, k, prm = 0.3, 2.0 * math.pi / 24.0, params(0.8, **PAPER)
    theta = float(ls.hcst_theta(t_star, phi, prm))
    dphi, dtheta, w = ls.longitudinal_seed(k, phi, prm, t_star=t_star, amplitude=2e-3)
    assert dphi == 2e-3
    v = np.array([dphi / phi, dtheta / theta, w / math.sqrt(theta)])
    st = ls.base_state(phi, theta, prm)
    lam = ls.longitudinal_eigenvalues(k, st)[0, 0]
    assert abs(lam.imag) == 0.0
    residual = ls.longitudinal_matrix(k, st) @ v - lam.real * v
    assert np.linalg.norm(residual) <= 1e-10 * abs(lam.real) * np.linalg.norm(v)
    # continuity, s dphi = -phi k w: the solids converge on the dense region (u = w sin(kx),
    # dphi cos(kx): w < 0 is flow towards x = 0), which is cooler than the mean
    assert w == pytest.approx(-lam.real * dphi / (phi * k), rel=1e-10)
    assert lam.real > 0.0 and w < 0.0 and dtheta < 0.0


def test_longitudinal_seed_refuses_an_oscillatory_dominant_mode():
    """phi 0.05, e 0.9, k = 0.5 at t* = 0: the dominant pair is -0.556 +- 0.383i (measured)."""
    with pytest.raises(ValueError, match="oscillatory"):
        ls.longitudinal_seed(0.5, 0.05, params(0.9, **PAPER))


# --- (e) first_unstable_time -------------------------------------------------------------------

@pytest.mark.parametrize(("mode", "box_length"), [("transverse", 8.0),
                                                  ("longitudinal", 12.0)])
def test_first_unstable_time_is_where_the_growth_rate_changes_sign(mode, box_length):
    """phi 0.3, e 0.9: measured t* 31.8 (vortex, L* 8) and 41.3 (clustering, L* 12); there the
    critical size of that mode is the box (tolerance 1e-6)."""
    phi, prm = 0.3, params(0.9, **PAPER)
    k = 2.0 * math.pi / box_length
    t_u = ls.first_unstable_time(box_length, phi, prm, mode)
    assert 1.0 < t_u < 200.0
    assert ls.scaled_growth_rate(k, 0.99 * t_u, phi, prm, mode) < 0.0
    assert ls.scaled_growth_rate(k, 1.01 * t_u, phi, prm, mode) > 0.0
    sizes = ls.critical_sizes(phi, prm, t_star=t_u)
    assert sizes[0 if mode == "transverse" else 1] == pytest.approx(box_length, rel=1e-6)


def test_first_unstable_time_zero_and_never():
    phi, prm = 0.3, params(0.9, **PAPER)
    # L* 20 is above the vortex L*_c(0) = 11.4: unstable at once
    assert ls.scaled_growth_rate(2.0 * math.pi / 20.0, 0.0, phi, prm) > 0.0
    assert ls.first_unstable_time(20.0, phi, prm) == 0.0
    # granular: L*_c = 15.5 at every time (phi 0.2, e 0.9), so L* 10 is never unstable
    assert math.isnan(ls.first_unstable_time(10.0, 0.2, params(0.9, **GRANULAR), t_max=1e3))


def test_first_unstable_time_stops_where_the_hcst_temperature_underflows(monkeypatch):
    """A never-unstable box whose theta_H underflows to 0 before t_max: nan, as documented (it
    raised 'theta = 0.0 is out of range' before the scan stopped there)."""
    real = ls.hcst_theta

    def underflowing(t_star, phi, prm):
        value = np.asarray(real(t_star, phi, prm), dtype=float)
        out = np.where(np.asarray(t_star) > 50.0, 0.0, value)
        return float(out) if out.ndim == 0 else out

    monkeypatch.setattr(ls, "hcst_theta", underflowing)
    assert math.isnan(ls.first_unstable_time(10.0, 0.2, params(0.9, **GRANULAR)))


# --- (f) critical sizes: trends ----------------------------------------------------------------

@pytest.fixture(scope="module")
def paper_sizes():
    """(vortex, clustering) L*_c at Re_T0 5, rho* 1000 by (phi, e, t*), two-fluid gas."""
    out = {}
    for e in (0.9, 0.8):
        prm = params(e, **PAPER)
        for phi in (0.1, 0.2, 0.3):
            for t in (0.0, 200.0):
                out[phi, e, t] = ls.critical_sizes(phi, prm, t_star=t)
    return out


def test_critical_sizes_fall_with_inelasticity_and_phi_at_t0(paper_sizes):
    """Measured at t* = 0, (vortex, clustering): e 0.9: phi 0.1 (25.3, 48.6), 0.2 (14.4, 28.4),
    0.3 (11.4, 22.4); e 0.8: (19.3, 34.3), (10.5, 19.7), (8.20, 15.4). The vortex (velocity)
    instability comes first: L*_c vortex < L*_c clustering."""
    for family in (0, 1):
        for phi in (0.1, 0.2, 0.3):
            s9, s8 = paper_sizes[phi, 0.9, 0.0][family], paper_sizes[phi, 0.8, 0.0][family]
            assert 0.0 < s8 < s9 < math.inf
        for e in (0.9, 0.8):
            series = [paper_sizes[phi, e, 0.0][family] for phi in (0.1, 0.2, 0.3)]
            assert series[0] > series[1] > series[2]
    for key, (vortex, clustering) in paper_sizes.items():
        if key[2] == 0.0:
            assert vortex < clustering, key


def test_critical_sizes_shrink_with_time(paper_sizes):
    """Measured at t* = 200, (vortex, clustering): e 0.9: phi 0.1 (9.64, 16.7), 0.2 (3.25, 1.91),
    0.3 (1.29, 0); e 0.8: (7.08, 9.18), (2.36, 0), (0.99, 0): smaller than at t* = 0 and
    ordered as there (non-strictly where both are 0); the clustering L*_c falls below the vortex
    one late (phi 0.2, e 0.9). garzo16's finding, every size unstable as t* grows: at t* = 500
    both are 0 at phi 0.3, e 0.9."""
    for (phi, e, t), sizes in paper_sizes.items():
        if t == 200.0:
            early = paper_sizes[phi, e, 0.0]
            for family in (0, 1):
                assert sizes[family] < early[family]
                s9, s8 = paper_sizes[phi, 0.9, t][family], paper_sizes[phi, 0.8, t][family]
                assert s8 < s9 or s8 == s9 == 0.0
    for e in (0.9, 0.8):
        for family in (0, 1):
            series = [paper_sizes[phi, e, 200.0][family] for phi in (0.1, 0.2, 0.3)]
            assert all(a > b or a == b == 0.0 for a, b in zip(series, series[1:], strict=False))
    assert paper_sizes[0.2, 0.9, 200.0][1] < paper_sizes[0.2, 0.9, 200.0][0]
    assert ls.critical_sizes(0.3, params(0.9, **PAPER), t_star=500.0) == (0.0, 0.0)


@pytest.mark.parametrize("gas", ls.GAS_MODELS)
def test_critical_sizes_rise_with_re_t0_towards_the_granular_ones(gas):
    """phi 0.2, e 0.9, t* = 0; measured (two-fluid) vortex 12.4, 14.4, 14.9 and clustering 23.6,
    28.4, 29.8 at Re_T0 1, 5, 30, below the granular 15.5 and 30.5 (the paper: L*_c decreases
    with decreasing Re_T0 and tends to the granular value as Re_T0 grows)."""
    granular = ls.critical_sizes(0.2, params(0.9, **GRANULAR), theta=1.0, gas=gas)
    rows = [ls.critical_sizes(0.2, params(0.9, 1000.0, re), t_star=0.0, gas=gas)
            for re in (1.0, 5.0, 30.0)]
    for family in (0, 1):
        series = [r[family] for r in rows] + [granular[family]]
        assert all(a < b for a, b in zip(series, series[1:], strict=False)), series


# --- (g) bad input -----------------------------------------------------------------------------

def test_bad_input_is_refused():
    prm = params(0.9, **PAPER)
    with pytest.raises(ValueError, match="gas = 'air' is not allowed"):
        ls.critical_sizes(0.2, prm, t_star=0.0, gas="air")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="gas = 'air' is not allowed"):
        ls.base_state(0.2, 1.0, prm, gas="air")  # type: ignore[arg-type]
    for phi in (0.0, 1.0, 1.2, math.nan):
        with pytest.raises(ValueError, match="phi = .* is out of range"):
            ls.critical_sizes(phi, prm, theta=1.0)
    with pytest.raises(ValueError, match="exactly one of theta"):
        ls.critical_sizes(0.2, prm, theta=1.0, t_star=0.0)
    with pytest.raises(ValueError, match="exactly one of theta"):
        ls.critical_wavenumbers(0.2, prm)
    with pytest.raises(ValueError, match="theta = .* is out of range"):
        ls.critical_sizes(0.2, prm, theta=-1.0)
    with pytest.raises(ValueError, match="t_star = .* is out of range"):
        ls.critical_sizes(0.2, prm, t_star=-1.0)
    with pytest.raises(ValueError, match="mode = 'sound'"):
        ls.integrate_mode(0.5, 1.0, 0.2, prm, mode="sound")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="initial must have 2 values"):
        ls.integrate_mode(0.5, 1.0, 0.2, prm, initial=(1.0,))
    with pytest.raises(ValueError, match="initial must have 3 values"):
        ls.integrate_mode(0.5, 1.0, 0.2, prm, mode="longitudinal", initial=(1.0, 0.0))
    with pytest.raises(ValueError, match="only field='velocity'"):
        ls.simulation_growth_rate(0.5, 0.0, 0.2, prm, field="temperature")
    with pytest.raises(ValueError, match="field = 'pressure'"):
        ls.simulation_growth_rate(0.5, 0.0, 0.2, prm, "longitudinal",
                                  field="pressure")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="box_length = 0"):
        ls.first_unstable_time(0.0, 0.2, prm)
    with pytest.raises(ValueError, match="t_max = 0.001 is out of range"):
        ls.first_unstable_time(8.0, 0.2, prm, t_max=1e-3)
    with pytest.raises(ValueError, match="k = 0"):
        ls.integrate_mode(0.0, 1.0, 0.2, prm)
