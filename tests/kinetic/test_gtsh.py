"""GTSH closures: the HCSt, the granular (Enskog) limit, the gas terms and the numba kernel.

Reference values are computed here from the published formulas: Garzó & Dufty, Phys. Rev. E 59,
5895 (1999) (GD99, the granular Enskog coefficients in the first Sonine approximation, with
``c* = 2 a2``), Chapman & Cowling's elastic Enskog dense-gas coefficients (first approximation),
van Noije & Ernst (1998) ``a2`` of the free and of the white-noise-driven gas, Koch & Sangani
(1999) dilute neighbour effect.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hcsflow.kinetic import gtsh, hcst

GRANULAR = 1e12  # rho*: no gas
PHIS = (0.01, 0.1, 0.2, 0.3, 0.4)
E_ZERO_A2 = 1.0 / math.sqrt(2.0)  # a2(e) = 0: every Sonine a2 term vanishes


def gd99(phi: float, e: float, theta: float, sonine: str = "gd99") -> dict[str, float]:
    """GD99 coefficients in the units of :mod:`hcsflow.kinetic.gtsh` (``d``, ``rho_s``, ``T0``).

    ``sonine="gtsh"`` replaces GD99's collision frequencies ``nu_eta*`` and ``nu_kappa*`` by
    the forms GTSH (7.8), (7.16) use (their ``a2`` terms differ; everything else is GD99's).
    """
    chi = float(hcst.chi(phi))
    dchi = (2.5 - phi) / (1.0 - phi) ** 4
    cs = 2.0 * float(hcst.a2(e))
    m, n = math.pi / 6.0, phi / (math.pi / 6.0)
    pstar = 1.0 + 2.0 * (1.0 + e) * phi * chi
    zeta0s = 5.0 / 12.0 * chi * (1.0 - e * e) * (1.0 + 3.0 * cs / 32.0)
    if sonine == "gd99":
        nu_eta = chi * (1.0 - 0.25 * (1.0 - e) ** 2) * (1.0 - cs / 64.0)
        nu_k = chi / 3.0 * (1.0 + e) * (1.0 + 33.0 / 16.0 * (1.0 - e)
                                         + (19.0 - 3.0 * e) / 1024.0 * cs)
    else:
        nu_eta = 0.25 * chi * (3.0 - e) * (1.0 + e) * (1.0 + 7.0 * cs / 32.0)
        nu_k = chi / 3.0 * (1.0 + e) * (1.0 + 33.0 / 16.0 * (1.0 - e)
                                         + (947.0 - 579.0 * e) / 512.0 * cs)
    gam = 128.0 / (5.0 * math.pi) * phi ** 2 * chi * (1.0 + e) * (1.0 - cs / 32.0)
    eta_k = (1.0 - 0.4 * (1.0 + e) * (1.0 - 3.0 * e) * phi * chi) / (nu_eta - 0.5 * zeta0s)
    eta = eta_k * (1.0 + 0.8 * phi * chi * (1.0 + e)) + 0.6 * gam
    kappa_k = (2.0 / 3.0 * (1.0 + 0.5 * (1.0 + pstar) * cs + 0.6 * phi * chi * (1.0 + e) ** 2
                            * (2.0 * e - 1.0 + (0.5 * (1.0 + e) - 5.0 / (3.0 * (1.0 + e))) * cs))
               / (nu_k - 2.0 * zeta0s))
    kappa = (kappa_k * (1.0 + 1.2 * phi * chi * (1.0 + e))
             + 256.0 / 25.0 * phi ** 2 / math.pi * chi * (1.0 + e) * (1.0 + 7.0 / 32.0 * cs))
    mu_k = 2.0 * ((1.0 + phi * dchi / chi) * zeta0s * kappa_k
                  + (pstar / 3.0 + 2.0 / 3.0 * phi * (1.0 + e) * (chi + phi * dchi)) * cs
                  - 0.8 * phi * chi * (1.0 + 0.5 * phi * dchi / chi) * (1.0 + e)
                  * (e * (1.0 - e) + 0.25 * (4.0 / 3.0 + e * (1.0 - e)) * cs)
                  ) / (2.0 * nu_k - 3.0 * zeta0s)
    mu = mu_k * (1.0 + 1.2 * phi * chi * (1.0 + e))
    lam = 3.0 / 8.0 * ((1.0 - e) * (5.0 * e * e + 4.0 * e - 1.0)
                       + cs / 12.0 * (159.0 * e + 3.0 * e * e - 19.0 - 15.0 * e ** 3)) * (1.0 + e)
    nu_gam = (1.0 + e) / 48.0 * chi * (128.0 - 96.0 * e + 15.0 * e * e - 15.0 * e ** 3
                                       + cs / 64.0 * (15.0 * e ** 3 - 15.0 * e * e + 498.0 * e
                                                      - 434.0))
    c_d = ((4.0 / 15.0 * lam * phi * chi + (pstar - 1.0) * (2.0 / 3.0 - e) * cs)
           / (0.5 * zeta0s + nu_gam + 5.0 * cs / 64.0 * (1.0 + 3.0 * cs / 64.0) * chi
              * (1.0 - e * e)))
    zeta1 = -(1.0 - e) * (pstar - 1.0) + 5.0 / 32.0 * (1.0 - e * e) * (1.0 + 3.0 * cs / 64.0) \
        * chi * c_d
    eta0 = 5.0 / 96.0 * math.sqrt(math.pi * theta)  # (5/16) sqrt(m T/pi)/d^2, m = pi/6
    kappa0 = 15.0 / 4.0 * eta0  # of grad theta
    nu0 = 96.0 / 5.0 * phi * math.sqrt(theta / math.pi)  # n T/eta0
    return {
        "pressure": phi * theta * pstar,
        "shear_viscosity": eta * eta0,
        "bulk_viscosity": gam * eta0,
        "conductivity": kappa * kappa0,
        "dufour": theta * kappa0 / n * mu / m,  # GD99's mu multiplies grad n = grad phi/m
        "cooling_rate": zeta0s * nu0,
        "cooling_divergence": zeta1,
    }


def granular(e: float) -> gtsh.GtshParameters:
    return gtsh.GtshParameters(e, GRANULAR, 5.0)


@pytest.mark.parametrize("phi", PHIS)
def test_granular_limit_equals_gd99_where_a2_vanishes(phi):
    """At e = 1/sqrt(2) (a2 = 0) GTSH without gas is GD99 to round-off, except zeta_U (GTSH's
    kinetic part rho_11 is a different Sonine solution; it is < 0.5% of zeta_U, below)."""
    c = gtsh.coefficients(phi, 0.7, granular(E_ZERO_A2)).as_dict()
    ref = gd99(phi, E_ZERO_A2, 0.7)
    for name, value in ref.items():
        if name == "cooling_divergence":
            assert float(c[name]) == pytest.approx(value, rel=5e-3), name
        else:
            assert float(c[name]) == pytest.approx(value, rel=1e-9), name


@pytest.mark.parametrize("e", (0.95, 0.9, 0.8, 0.7, 0.5))
@pytest.mark.parametrize("phi", PHIS)
def test_granular_limit_is_gd99_with_gtsh_collision_frequencies(phi, e):
    """For any e, GTSH without gas equals GD99 with GTSH's nu_eta, nu_kappa (the only
    differences are those two a2 terms), to round-off (zeta_U: 1%)."""
    c = gtsh.coefficients(phi, 0.5, granular(e)).as_dict()
    ref = gd99(phi, e, 0.5, sonine="gtsh")
    for name, value in ref.items():
        tol = 1e-2 if name == "cooling_divergence" else 1e-9
        assert float(c[name]) == pytest.approx(value, rel=tol), name


@pytest.mark.parametrize("e", (0.95, 0.9, 0.8, 0.7))
@pytest.mark.parametrize("phi", PHIS)
def test_granular_limit_against_gd99(phi, e):
    """Against GD99 itself for 0.7 <= e < 1 (|a2| <= 0.015): p, zeta_0, bulk viscosity exact;
    shear viscosity within 1%, conductivity within 3%, Dufour-like coefficient within 11%,
    zeta_U within 1% (measured maxima 0.72%, 2.6%, 10.3%, 0.39% over this grid)."""
    c = gtsh.coefficients(phi, 1.0, granular(e)).as_dict()
    ref = gd99(phi, e, 1.0)
    tol = {"pressure": 1e-12, "cooling_rate": 1e-12, "bulk_viscosity": 1e-12,
           "shear_viscosity": 1e-2, "conductivity": 3e-2, "dufour": 0.11,
           "cooling_divergence": 1e-2}
    for name, value in ref.items():
        assert float(c[name]) == pytest.approx(value, rel=tol[name]), name


@pytest.mark.parametrize("phi", PHIS)
def test_elastic_limit_is_the_enskog_dense_gas(phi):
    """e = 1: the Enskog coefficients of elastic spheres (Chapman & Cowling, first
    approximation), with y = 4 phi chi: eta/eta0 = (1 + 0.8 y + (4/25)(1 + 12/pi) y^2)/chi,
    kappa/kappa0 = (1 + 1.2 y + (9/25)(1 + 32/(9 pi)) y^2)/chi, lambda/eta0 = (16/(5 pi)) y^2/chi,
    p = n T (1 + y), zeta_0 = zeta_U = mu = 0 (to 1e-6: rho* = 1e12 leaves a trace of gas)."""
    theta = 0.4
    c = gtsh.coefficients(phi, theta, granular(1.0)).as_dict()
    chi = float(hcst.chi(phi))
    y = 4.0 * phi * chi
    eta0 = 5.0 / 96.0 * math.sqrt(math.pi * theta)
    assert float(c["shear_viscosity"]) == pytest.approx(
        eta0 * (1.0 + 0.8 * y + 4.0 / 25.0 * (1.0 + 12.0 / math.pi) * y * y) / chi, rel=1e-6)
    assert float(c["conductivity"]) == pytest.approx(
        3.75 * eta0 * (1.0 + 1.2 * y + 9.0 / 25.0 * (1.0 + 32.0 / (9.0 * math.pi)) * y * y) / chi,
        rel=1e-6)
    assert float(c["bulk_viscosity"]) == pytest.approx(eta0 * 16.0 / (5.0 * math.pi) * y * y / chi,
                                                       rel=1e-12)
    assert float(c["pressure"]) == pytest.approx(phi * theta * (1.0 + y), rel=1e-12)
    for name in ("cooling_rate", "cooling_divergence"):
        assert abs(float(c[name])) < 1e-12
    assert abs(float(c["dufour"])) < 1e-6 * float(c["conductivity"])


@pytest.mark.parametrize("phi", (0.05, 0.1, 0.2, 0.3, 0.4))
@pytest.mark.parametrize("e", (0.9, 0.8))
@pytest.mark.parametrize("re_t0,k_form", [(5.0, "mfix_exa"), (30.0, "mfix_exa"),
                                          (10.0, "sqrt_phi"), (5.0, "mfix_21_3")])
def test_uniform_state_is_the_hcst(phi, e, re_t0, k_form):
    """The uniform energy equation, -(zeta_0 + 2 gamma/m) theta, is theory's
    -(A theta^(3/2) + B theta) at every theta (1e-12)."""
    params = gtsh.GtshParameters(e, 1000.0, re_t0, k_form=k_form)
    h = hcst.hcst_coefficients(phi, e, re_t0, 1000.0, k_form)
    theta = np.geomspace(1e-6, 1.0, 13)
    assert np.allclose(gtsh.uniform_cooling_rate(phi, theta, params),
                       -(h.A * theta ** 1.5 + h.B * theta), rtol=1e-12, atol=0.0)


def test_sonine_coefficient_free_and_white_noise_driven():
    """a2 of (6.21): zeta* = 0 gives van Noije & Ernst's free a2; zeta* = zeta_0* at a2 = 0
    (heating balances cooling) gives their white-noise-driven
    16 (1-e)(1-2e^2)/(241 - 177e + 30e^2(1-e))."""
    for e in (0.3, 0.5, 0.7, 0.8, 0.9, 0.99):
        for chi in (1.0, 2.5):
            assert gtsh.sonine_a2(e, chi, 0.0) == pytest.approx(float(hcst.a2(e)), rel=1e-12)
            zeta0_star = 2.0 / 3.0 * math.sqrt(2.0 * math.pi) * chi * (1.0 - e * e)
            driven = 16.0 * (1.0 - e) * (1.0 - 2.0 * e * e) / (241.0 - 177.0 * e
                                                                 + 30.0 * e * e * (1.0 - e))
            assert gtsh.sonine_a2(e, chi, zeta0_star) == pytest.approx(driven, rel=1e-12)


def test_numba_twins_equal_theory():
    """The scalar closures of the kernel are hcsflow.kinetic.hcst's (1e-13)."""
    for phi in (1e-4, 0.05, 0.2, 0.35, 0.55):
        assert gtsh._chi(phi) == pytest.approx(float(hcst.chi(phi)), rel=1e-13)
        assert gtsh._r0(phi, 0.01) == pytest.approx(float(hcst.r0(phi, 0.01)), rel=1e-13)
        for form, code in gtsh.K_FORM_CODES.items():
            assert gtsh._k_coef(phi, code) == pytest.approx(
                float(hcst.k_coefficient(phi, form)), rel=1e-13)
        for re in (0.0, 1e-3, 0.7, 15.0, 300.0):
            assert gtsh._beetstra_f(phi, re) == pytest.approx(
                float(hcst.beetstra_drag(phi, re)), rel=1e-13)


def _phi_derivative(f, phi: float, h: float = 1e-6) -> float:
    return phi * (f(phi * (1 + h)) - f(phi * (1 - h))) / (2.0 * phi * h)


@pytest.mark.parametrize("phi", (0.02, 0.15, 0.3, 0.45))
def test_phi_derivatives_against_central_differences(phi):
    """phi d/dphi of chi, R0, K (both forms), R_d and S* against central differences (1e-7)."""
    assert phi * gtsh._dchi(phi) == pytest.approx(
        _phi_derivative(lambda p: gtsh._chi(p), phi), rel=1e-7)
    assert gtsh._phi_dr0(phi, 0.01) == pytest.approx(
        _phi_derivative(lambda p: gtsh._r0(p, 0.01), phi), rel=1e-7)
    for code in gtsh.K_FORM_CODES.values():
        assert gtsh._phi_dk(phi, code) == pytest.approx(
            _phi_derivative(lambda p, c=code: gtsh._k_coef(p, c), phi), rel=1e-7)
    assert gtsh._phi_d_drag_resistance(phi) == pytest.approx(
        _phi_derivative(gtsh._drag_resistance, phi), rel=1e-7)
    assert gtsh._phi_ds_star(phi) == pytest.approx(_phi_derivative(gtsh._s_star, phi), rel=1e-7)


def test_thermal_drag_rate_is_36_rdiss_over_rho_re_at_local_re_t():
    """2 gamma/m = 36 R_diss(phi, Re_T0 sqrt(theta))/(rho* Re_T0), kernel and wrapper."""
    params = gtsh.GtshParameters(0.9, 1000.0, 5.0)
    phi, theta = np.array([0.05, 0.2, 0.4]), np.array([1.0, 0.1, 1e-4])
    expected = 36.0 * hcst.r_diss(phi, 5.0 * np.sqrt(theta)) / (1000.0 * 5.0)
    assert np.allclose(gtsh.coefficients(phi, theta, params).thermal_drag_rate, expected,
                       rtol=1e-13)
    assert np.allclose(gtsh.thermal_drag_rate(phi, theta, params), expected, rtol=1e-13)


def test_gas_corrections_of_the_kinetic_viscosity():
    """e = 1 and phi -> 0 (no collisional transfer, nu_eta = nu0): the kinetic viscosity with
    gas is n T/(nu0 + gamma/m) (GTSH (7.7) with zeta_0 = 0, xi = 0), 1e-4 (phi = 1e-6)."""
    params = gtsh.GtshParameters(1.0, 1000.0, 5.0)
    phi, theta = 1e-6, 0.3
    c = gtsh.coefficients(phi, theta, params)
    nu0 = 96.0 / 5.0 * phi * math.sqrt(theta / math.pi)
    gamma_m = 0.5 * float(c.thermal_drag_rate)
    assert float(c.shear_viscosity) == pytest.approx(phi * theta / (nu0 + gamma_m), rel=1e-4)
    # and the granular one is n T/nu0: the gas lowers it by nu0/(nu0 + gamma/m) (~1/780 here)
    granular_eta = float(gtsh.coefficients(phi, theta, granular(1.0)).shear_viscosity)
    assert float(c.shear_viscosity) / granular_eta == pytest.approx(nu0 / (nu0 + gamma_m),
                                                                    rel=1e-4)


@pytest.mark.parametrize("e", (0.9, 0.5))
def test_conductivity_finite_and_positive_down_to_dilute_drag_dominated_cells(e):
    """The capped denominator of kappa_k* (module docstring, (iii)): kappa > 0 and finite for
    phi from 1e-7 to 0.6 at rho* = 1000, Re_T0 = 5, theta = 1e-6..1 (a property; the values
    themselves are checked against GD99 and the elastic Enskog gas above)."""
    params = gtsh.GtshParameters(e, 1000.0, 5.0)
    phi = np.geomspace(1e-7, 0.6, 60)[:, None]
    theta = np.geomspace(1e-6, 1.0, 7)[None, :]
    c = gtsh.coefficients(phi, theta, params)
    assert np.all(np.isfinite(c.conductivity)) and np.all(c.conductivity > 0.0)
    assert np.all(np.isfinite(c.dufour))


def test_mean_drag_is_beetstra():
    """beta = hcst.beetstra_beta(phi, (1-phi) Re_T0 |slip|, 1/(rho* Re_T0)), kernel and
    wrapper (1e-13), zero slip included."""
    params = gtsh.GtshParameters(0.9, 1000.0, 5.0)
    for phi in (0.05, 0.2, 0.4):
        for slip in (0.0, 1e-3, 0.5, 4.0):
            ref = float(hcst.beetstra_beta(phi, (1 - phi) * 5.0 * slip, 1.0 / 5000.0))
            assert gtsh.mean_drag_beta(phi, slip, 1000.0, 5.0) == pytest.approx(ref, rel=1e-13)
            assert float(gtsh.mean_drag(phi, slip, params)) == pytest.approx(ref, rel=1e-13)


def test_neighbour_source_dilute_koch_sangani_and_scaling():
    """S_ne -> Koch's dilute 81 phi mu_g^2 |w|^2/sqrt(pi theta) as phi -> 0 (S* -> 1; 1e-3 at
    phi = 1e-7), is proportional to |w|^2/sqrt(theta), vanishes at phi >= 0.64356, and is off
    when neighbour_effect is False."""
    mu_g = 1.0 / (1000.0 * 5.0)
    phi, theta, w2 = 1e-7, 0.25, 2.0
    dilute = 81.0 * phi * mu_g ** 2 * w2 / math.sqrt(math.pi * theta)
    assert gtsh.neighbour_source(phi, theta, w2, 1000.0, 5.0) == pytest.approx(dilute, rel=1e-3)
    s = gtsh.neighbour_source(0.2, 0.25, 1.0, 1000.0, 5.0)
    assert gtsh.neighbour_source(0.2, 0.0625, 3.0, 1000.0, 5.0) == pytest.approx(6.0 * s,
                                                                              rel=1e-12)
    assert gtsh.neighbour_source(0.65, 1.0, 1.0, 1000.0, 5.0) == 0.0
    on, off = gtsh.GtshParameters(0.9, 1000.0, 5.0), gtsh.GtshParameters(0.9, 1000.0, 5.0,
                                                                        neighbour_effect=False)
    assert float(gtsh.neighbour(0.2, 0.25, 1.0, on)) == pytest.approx(s, rel=1e-13)
    assert float(gtsh.neighbour(0.2, 0.25, 1.0, off)) == 0.0


def test_slip_enters_through_the_neighbour_effect_only_when_on():
    """With slip, xi > 0 enlarges the denominator of eta_k (7.7), which falls (with xi/theta >>
    nu_eta here the kinetic part all but vanishes: eta -> its collisional part); with the effect
    off the slip is ignored."""
    on = gtsh.GtshParameters(0.8, 10.0, 1.0)
    off = gtsh.GtshParameters(0.8, 10.0, 1.0, neighbour_effect=False)
    base = gtsh.coefficients(0.1, 0.01, on)
    slipping = gtsh.coefficients(0.1, 0.01, on, slip_squared=1.0)
    assert float(slipping.shear_viscosity) < 0.9 * float(base.shear_viscosity)
    huge = gtsh.coefficients(0.1, 0.01, on, slip_squared=1e6)
    chi, e = float(hcst.chi(0.1)), 0.8
    collisional = 0.6 * float(huge.bulk_viscosity)  # a2 -> 0 as zeta* -> infinity
    assert float(huge.shear_viscosity) == pytest.approx(collisional, rel=1e-3)
    assert float(huge.bulk_viscosity) == pytest.approx(
        128 / (5 * math.pi) * 0.01 * chi * (1 + e) * 5 / 96 * math.sqrt(math.pi * 0.01), rel=1e-5)
    assert float(gtsh.coefficients(0.1, 0.01, off, slip_squared=1.0).shear_viscosity) == \
        float(base.shear_viscosity)
    # pressure and thermal drag do not depend on the slip
    assert float(slipping.pressure) == float(base.pressure)
    assert float(slipping.thermal_drag_rate) == float(base.thermal_drag_rate)


def test_kernel_api_order_shape_and_guards():
    """The njit kernel's tuple follows COEFFICIENTS (the wrapper's fields), arrays broadcast,
    phi <= 0 or theta <= 0 give zeros, and bad parameters are refused."""
    params = gtsh.GtshParameters(0.9, 1000.0, 5.0, k_form="sqrt_phi")
    raw = gtsh.gtsh_coefficients(0.2, 0.5, 0.9, 1000.0, 5.0, 0.01, 1)
    wrapped = gtsh.coefficients(0.2, 0.5, params).as_dict()
    assert tuple(wrapped) == gtsh.COEFFICIENTS
    assert raw == tuple(float(wrapped[n]) for n in gtsh.COEFFICIENTS)
    arr = gtsh.coefficients(np.array([[0.1], [0.2]]), np.array([1.0, 0.5, 0.1]), params)
    assert arr.shear_viscosity.shape == (2, 3)
    assert gtsh.gtsh_coefficients(0.0, 1.0, 0.9, 1000.0, 5.0, 0.01, 0) == (0.0,) * 8
    assert gtsh.gtsh_coefficients(0.2, 0.0, 0.9, 1000.0, 5.0, 0.01, 0) == (0.0,) * 8
    with pytest.raises(ValueError):
        gtsh.GtshParameters(0.9, 1000.0, 5.0, k_form="other")  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        gtsh.coefficients(0.2, -1.0, params)
