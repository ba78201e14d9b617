"""Tests of hcsflow.kinetic.hcst (closures and the HCSt) against published values, limits, series,
identities and numerical integration, never against the formula under test retyped."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from hcsflow.kinetic import hcst

CONDITIONS = [(p, e, r) for p in (0.1, 0.2, 0.3) for e in (0.9, 0.8) for r in (5.0, 10.0, 30.0)]

# The paper (the onset-of-clustering study of Fullmer et al.), Table 1, the
# Re_T0 = 5 column: (phi, e) -> printed t*_inf. The Re_T0 = 10 and 30 columns do not follow from
# the stated model (README.md, physics.md) and are not used as references.
TABLE1_RE5 = {(0.1, 0.9): 353.0, (0.2, 0.9): 223.0, (0.3, 0.9): 142.0,
              (0.1, 0.8): 296.0, (0.2, 0.8): 185.0, (0.3, 0.8): 117.0}


# --- radial distribution at contact (Carnahan-Starling) ---------------------------------------

def test_chi_carnahan_starling_values():
    # (1 - phi/2)/(1 - phi)^3 by hand: phi = 0.2 -> 0.9/0.512
    assert hcst.chi(0.2) == pytest.approx(0.9 / 0.512, rel=1e-15)
    assert hcst.chi(0.3) == pytest.approx(0.85 / 0.343, rel=1e-15)
    np.testing.assert_allclose(hcst.chi(np.array([0.2, 0.3])), [0.9 / 0.512, 0.85 / 0.343])


def test_chi_from_the_carnahan_starling_equation_of_state():
    """The hard-sphere pressure route: Z = p/(n kT) = 1 + 4 phi chi, with Carnahan & Starling's
    (1969) Z = (1 + phi + phi^2 - phi^3)/(1 - phi)^3. Tolerance 1e-13: the two are algebraically
    identical, so only round-off (a few ulp, amplified by 1/(1-phi)^3 <= 16) separates them."""
    phi = np.linspace(0.01, 0.6, 60)
    z = (1.0 + phi + phi**2 - phi**3) / (1.0 - phi) ** 3
    np.testing.assert_allclose(hcst.chi(phi), (z - 1.0) / (4.0 * phi), rtol=1e-13)


@pytest.mark.parametrize("phi", [0.05, 0.2, 0.4, 0.6])
def test_chi_is_the_carnahan_starling_virial_series(phi):
    """Carnahan & Starling built Z from the virial coefficients n^2 + 3n (Z = 1 + sum_n (n^2 + 3n)
    phi^n), so chi = (Z - 1)/(4 phi) = sum_n (n^2 + 3n)/4 phi^(n-1). 400 terms leave a tail
    below 0.6^400 ~ 1e-89; tolerance 1e-13 is summation round-off."""
    n = np.arange(1, 401, dtype=float)
    series = float(np.sum((n**2 + 3.0 * n) / 4.0 * phi ** (n - 1.0)))
    assert hcst.chi(phi) == pytest.approx(series, rel=1e-13)


def test_chi_low_density_limit_is_the_exact_third_virial_coefficient():
    """Exact hard-sphere virial coefficients B2 = 4, B3 = 10 (in phi) give chi = 1 + 5/2 phi +
    O(phi^2). At phi = 1e-6 the O(phi^2) term (4.59 phi^2 exactly, 4.5 phi^2 for CS) moves
    the slope by 2e-6 relative; round-off in chi - 1 ~ 2.5e-6 is 1e-10; tolerance 1e-5."""
    phi = 1e-6
    assert (hcst.chi(phi) - 1.0) / phi == pytest.approx(2.5, rel=1e-5)


# --- second Sonine coefficient and Haff's cooling rate -------------------------------------------

def _sonine_collision_moments(restitution: float) -> dict[int, tuple[float, float]]:
    """Collision moments mu_p = -int dc1 dc2 de Theta(g.e) (g.e) f f Delta(c1^p) (p = 2, 4) of
    inelastic hard spheres for f = phi_M(c) [1 + a2 S2(c^2)] (phi_M = pi^-3/2 exp(-c^2),
    S2(x) = x^2/2 - 5x/2 + 15/8), as (a2^0 coefficient, a2^1 coefficient), the a2^2 term dropped
    as in van Noije & Ernst's linear Sonine approximation.

    Computed by quadrature, independently of any closed form: centre-of-mass and relative
    velocities C = (c1 + c2)/2, g = c1 - c2 (f f = pi^-3 exp(-2 C^2 - g^2/2) (1 + ...)); by
    isotropy the collision normal is fixed along z (a factor 4 pi); Gauss-Hermite in C_x, C_y,
    C_z, g_x, g_y (6 nodes: exact for the degree-8 polynomials here) and Gauss-Legendre in
    g_z on (0, 12) (truncation exp(-72)). Post-collision c1' = c1 - (1+e)/2 g_z z, c2' = c2 +
    (1+e)/2 g_z z; Delta(c1^p) is symmetrised over both particles.
    """
    x, w = np.polynomial.hermite.hermgauss(6)
    c_nodes, c_weights = x / math.sqrt(2.0), w / math.sqrt(2.0)  # weight exp(-2 C^2)
    g_nodes, g_weights = x * math.sqrt(2.0), w * math.sqrt(2.0)  # weight exp(-g^2/2)
    y, wy = np.polynomial.legendre.leggauss(60)
    gz_nodes = 6.0 * (y + 1.0)
    gz_weights = 6.0 * wy * np.exp(-0.5 * gz_nodes**2)
    cx, cy, cz, gx, gy, gz = np.meshgrid(c_nodes, c_nodes, c_nodes, g_nodes, g_nodes, gz_nodes,
                                         indexing="ij", sparse=True)
    weight = np.einsum("a,b,c,d,e,f->abcdef", c_weights, c_weights, c_weights, g_weights,
                       g_weights, gz_weights) / math.pi**3
    c1 = (cx + gx / 2, cy + gy / 2, cz + gz / 2)
    c2 = (cx - gx / 2, cy - gy / 2, cz - gz / 2)
    kick = 0.5 * (1.0 + restitution) * gz
    c1_after = (c1[0], c1[1], c1[2] - kick)
    c2_after = (c2[0], c2[1], c2[2] + kick)

    def speed2(c):
        return c[0] ** 2 + c[1] ** 2 + c[2] ** 2

    def sonine2(s):
        return s**2 / 2.0 - 5.0 * s / 2.0 + 15.0 / 8.0

    correction = sonine2(speed2(c1)) + sonine2(speed2(c2))
    moments = {}
    for p in (2, 4):
        k = p // 2
        delta = 0.5 * (speed2(c1_after) ** k - speed2(c1) ** k
                       + speed2(c2_after) ** k - speed2(c2) ** k)
        integrand = -4.0 * math.pi * weight * gz * delta
        moments[p] = (float(np.sum(integrand)), float(np.sum(integrand * correction)))
    return moments


def _a2_from_collision_integral(restitution: float) -> tuple[float, float]:
    """a2 and mu_2 of the HCS scaling solution from the quadrature above.

    The scaled Boltzmann equation (mu_2/3)(3 + c.d/dc) f = I(f, f), multiplied by c^p and
    integrated, gives mu_p = (p/3) mu_2 <c^p>; p = 4 with <c^4> = (15/4)(1 + a2): mu_4 =
    5 (1 + a2) mu_2, linearised in a2.
    """
    moments = _sonine_collision_moments(restitution)
    (m20, m21), (m40, m41) = moments[2], moments[4]
    a2 = (5.0 * m20 - m40) / (m41 - 5.0 * m20 - 5.0 * m21)
    return a2, m20 + a2 * m21


def test_a2_published_value_and_zeros():
    # van Noije & Ernst (1998), quoted in physics.md: about -0.0146 at e = 0.9
    assert hcst.a2(0.9) == pytest.approx(-0.0146, abs=5e-5)
    # elastic spheres: the Maxwellian, a2 = 0 exactly
    assert hcst.a2(1.0) == 0.0
    # a2 changes sign at e = 1/sqrt(2) (van Noije & Ernst); 1e-15 absolute is round-off
    assert hcst.a2(2.0**-0.5) == pytest.approx(0.0, abs=1e-15)
    assert hcst.a2(0.6) > 0.0 > hcst.a2(0.8)


@pytest.mark.parametrize("restitution", [0.3, 0.5, 0.8, 0.9, 0.95, 0.99])
def test_a2_from_the_collision_integral(restitution):
    """a2 solved from collision moments computed by quadrature (no closed form involved).
    Tolerance 1e-10: the quadrature is exact up to round-off (observed ~1e-14)."""
    a2, _ = _a2_from_collision_integral(restitution)
    assert hcst.a2(restitution) == pytest.approx(a2, rel=1e-10)


@pytest.mark.parametrize(("phi", "chi_hand"), [(0.1, 0.95 / 0.729), (0.2, 0.9 / 0.512),
                                               (0.3, 0.85 / 0.343)])
@pytest.mark.parametrize("restitution", [0.5, 0.8, 0.9])
def test_haff_coefficient_from_the_collision_integral(phi, chi_hand, restitution):
    """Enskog cooling rate from the second collision moment: with f normalised to n, v_T =
    sqrt(2T), d(3T)/dt = -chi d^2 n v_T^3 mu_2, so zeta = (2 sqrt2/3) chi d^2 n sqrt(T) mu_2 and,
    with n = 6 phi/(pi d^3), A_c = zeta d/sqrt(T) = (4 sqrt2/pi) phi chi mu_2; mu_2 and a2 from
    the quadrature. Tolerance 1e-10: quadrature round-off."""
    _, mu2 = _a2_from_collision_integral(restitution)
    expected = 4.0 * math.sqrt(2.0) / math.pi * phi * chi_hand * mu2
    assert hcst.haff_coefficient(phi, restitution) == pytest.approx(expected, rel=1e-10)


# --- mean drag (Beetstra, van der Hoef & Kuipers 2007) -------------------------------------------

def test_beetstra_dilute_stokes_limit_and_growth_with_re():
    # an isolated sphere in Stokes flow: F -> 1 as phi -> 0 (the 1.5 sqrt(phi) term is 1.5e-5)
    assert hcst.beetstra_drag(1e-10, 0.0) == pytest.approx(1.0, abs=1e-4)
    phi = 0.2
    # drag grows with Re
    assert hcst.beetstra_drag(phi, 10.0) > hcst.beetstra_drag(phi, 1.0) > hcst.beetstra_drag(
        phi, 0.0)


@pytest.mark.parametrize("phi", [0.05, 0.2, 0.45])
def test_beetstra_stokes_to_inertial_regimes(phi):
    """Re -> 0: the inertial branch vanishes continuously (at Re = 1e-12 it is below 1e-15,
    tolerance 1e-12) and F is flat in Re (log-slope < 1e-6 between Re 1e-6 and 1e-5).
    Re -> infinity: drag quadratic in the slip, F proportional to Re: the log-slope between
    Re 1e8 and 1e10 is within 1% of 1 (the 8.4 Re^-0.343 term still holds it ~0.2% below 1)."""
    f0 = hcst.beetstra_drag(phi, 0.0)
    assert hcst.beetstra_drag(phi, 1e-12) == pytest.approx(f0, rel=1e-12)

    def slope(re_lo, re_hi):
        return (math.log(hcst.beetstra_drag(phi, re_hi) / hcst.beetstra_drag(phi, re_lo))
                / math.log(re_hi / re_lo))

    assert 0.0 <= slope(1e-6, 1e-5) < 1e-6
    assert 0.99 < slope(1e8, 1e10) < 1.0


@pytest.mark.parametrize(("phi", "tolerance"), [(0.6, 0.01), (0.9, 1e-4), (0.99, 1e-8)])
def test_beetstra_beta_dense_limit_is_carman_kozeny(phi, tolerance):
    """A fixed dense bed: the gas balance 0 = -(1-phi) dp/dx - beta U (drag only, the
    pressure-gradient force acts separately) gives -dp/dx = beta U/(1-phi); Carman-Kozeny
    (Kozeny constant 180, superficial velocity U_s = (1-phi) U) gives -dp/dx =
    180 mu phi^2 U_s/((1-phi)^3 d^2). The Beetstra law's dilute part vanishes as phi -> 1:
    tolerances 1% at phi = 0.6 (near random close packing; that part is 0.9% there), then
    1e-4 and 1e-8 closer to 1."""
    mu_f, d, slip = 1.8e-5, 1e-4, 0.01  # SI numbers (air, 100 um, 1 cm/s)
    dpdx = hcst.beetstra_beta(phi, 0.0, mu_f, d) * slip / (1.0 - phi)
    carman_kozeny = 180.0 * mu_f * phi**2 * (1.0 - phi) * slip / ((1.0 - phi) ** 3 * d**2)
    assert dpdx == pytest.approx(carman_kozeny, rel=tolerance)


@pytest.mark.parametrize("phi", [0.1, 0.3])
def test_beetstra_beta_per_volume_is_the_force_per_particle_times_n(phi):
    """beta (u_g - v) per unit volume = n x (force on one particle 3 pi mu d (1-phi) F (u_g - v)),
    n = phi/(pi d^3/6): the per-particle and per-volume forms of physics.md agree (round-off)."""
    mu_f, d, re = 1.8e-5, 1e-4, 7.0
    n = phi / (math.pi * d**3 / 6.0)
    per_particle = 3.0 * math.pi * mu_f * d * (1.0 - phi) * hcst.beetstra_drag(phi, re)
    assert hcst.beetstra_beta(phi, re, mu_f, d) == pytest.approx(n * per_particle, rel=1e-13)


# --- thermal drag (Wylie, Koch & Ladd 2003) ------------------------------------------------------

def test_r0_dilute_limit_is_the_isolated_sphere_and_brinkman_screening():
    """R0 -> 1 (Stokes drag of an isolated sphere) as phi -> 0; the leading correction is the
    Brinkman-screening term of a dilute random array, 1 + (3/sqrt2) phi^1/2 + (135/64) phi ln phi
    + O(phi) (Childress 1972; Hinch 1977; Kim & Russel 1985).
    phi = 1e-12: R0 - 1 = 2.1e-6, so 1 within 1e-5; the sqrt coefficient within 1e-4 (the
    phi ln phi and O(phi) terms move it by 2e-5).
    phi ln phi coefficient from D(phi) = (R0 - 1 - 3 sqrt(phi/2))/phi = (135/64) ln phi + c +
    O(phi): [D(1e-6) - D(1e-8)]/ln(100), within 1e-4 (the O(phi) terms give 5e-6)."""
    assert hcst.r0(1e-12) == pytest.approx(1.0, abs=1e-5)
    phi = 1e-12
    assert (hcst.r0(phi) - 1.0) / math.sqrt(phi) == pytest.approx(3.0 / math.sqrt(2.0), rel=1e-4)

    def remainder(p):
        return (hcst.r0(p) - 1.0 - 3.0 / math.sqrt(2.0) * math.sqrt(p)) / p

    assert (remainder(1e-6) - remainder(1e-8)) / math.log(100.0) == pytest.approx(
        135.0 / 64.0, rel=1e-4)


@pytest.mark.parametrize("k_form", hcst.K_FORMS)
def test_r_diss_stokes_limit_and_the_k_forms(k_form):
    phi = 0.25
    # Re_T -> 0: only the Stokes part R0 remains
    assert hcst.r_diss(phi, 0.0, k_form) == pytest.approx(
        hcst.r0(phi, hcst.DEFAULT_EPS_M, k_form), rel=1e-15)
    # the two K forms agree within ~10% at phi = 0.2 (both fits of the same LB data)
    assert hcst.k_coefficient(0.2, "sqrt_phi") == pytest.approx(
        hcst.k_coefficient(0.2, "mfix_exa"), rel=0.1)


@pytest.mark.parametrize("phi", [0.02, 0.05, 0.1])
def test_mfix_21_3_keeps_only_the_dilute_stokes_term_at_low_phi(phi):
    """MFiX 21.3's G_gtsh (kintheory_mod): K = 0 and R0 = 1 + 3 sqrt(phi/2) for phi <= 0.1,
    a closed form typed from that source (phi 0.05: 1.474342)."""
    expected = 1.0 + 3.0 * math.sqrt(phi / 2.0)
    assert hcst.r_diss(phi, 7.0, "mfix_21_3") == pytest.approx(expected, rel=1e-14)
    assert hcst.k_coefficient(phi, "mfix_21_3") == 0.0
    assert hcst.r0(0.05, hcst.DEFAULT_EPS_M, "mfix_21_3") == pytest.approx(1.474342, rel=1e-6)
    # above phi 0.1 the full Wylie-Koch-Ladd R0, still without K Re_T
    assert hcst.r_diss(0.2, 7.0, "mfix_21_3") == pytest.approx(hcst.r0(0.2), rel=1e-14)


# --- the HCSt -----------------------------------------------------------------------------------

@pytest.mark.parametrize(("phi", "restitution", "re_t0"), CONDITIONS)
@pytest.mark.parametrize("k_form", hcst.K_FORMS)
def test_closed_form_matches_ode_integration(phi, restitution, re_t0, k_form):
    """y(t*) closed form against dT/dt = -zeta T - (2 gamma/m) T integrated directly, to 1e-8."""
    rho_star = 1000.0
    a_c = hcst.haff_coefficient(phi, restitution)
    r0_phi = hcst.r0(phi, hcst.DEFAULT_EPS_M, k_form)
    k = hcst.k_coefficient(phi, k_form)

    def rhs(_t, y):
        re_t = re_t0 * math.sqrt(max(y[0], 0.0))
        zeta = a_c * math.sqrt(max(y[0], 0.0))
        drag = 36.0 * (r0_phi + k * re_t) / (rho_star * re_t0)
        return [-(zeta + drag) * y[0]]

    t_eval = np.array([0.5, 5.0, 20.0, 100.0, 200.0, 400.0])
    sol = solve_ivp(rhs, (0.0, t_eval[-1]), [1.0], t_eval=t_eval, method="DOP853",
                    rtol=1e-13, atol=1e-20)
    closed = hcst.temperature_ratio(t_eval, phi, restitution, re_t0, rho_star, k_form)
    np.testing.assert_allclose(closed, sol.y[0], rtol=1e-8)


@pytest.mark.parametrize(("phi", "restitution"), [(0.1, 0.9), (0.2, 0.9), (0.3, 0.8)])
def test_granular_haff_limit(phi, restitution):
    """rho* -> infinity: the gas-solid HCSt tends to Haff's law y = (1 + A t*/2)^-2."""
    t = np.linspace(0.0, 50.0, 11)
    haff = hcst.haff_temperature_ratio(t, phi, restitution)
    gas = hcst.temperature_ratio(t, phi, restitution, 5.0, rho_star=1e12)
    np.testing.assert_allclose(gas, haff, rtol=1e-7)
    # and the gas only ever cools it faster
    assert np.all(hcst.temperature_ratio(t[1:], phi, restitution, 5.0) < haff[1:])


# --- the frozen state ----------------------------------------------------------------------------

def test_frozen_time_issue_value():
    # Table 1, phi 0.2, e 0.9, Re_T0 5: printed 223
    assert hcst.frozen_time(0.2, 0.9, 5) == pytest.approx(223.0, rel=0.005)


@pytest.mark.parametrize(("phi", "restitution"), sorted(TABLE1_RE5))
def test_frozen_time_reproduces_table1_re5_column(phi, restitution):
    """The whole Re_T0 = 5 column of the paper's Table 1 (rho* = 1000): the printed values are
    integers, so the model must round to each of them (tolerance 0.5 absolute). This checks the
    chain chi, a2, A_c, R0, K, F* and Re_Tinf together; e.g. eps_m = 0.02 instead of 0.01 shifts
    every entry by 7-10."""
    printed = TABLE1_RE5[(phi, restitution)]
    assert hcst.frozen_time(phi, restitution, 5.0) == pytest.approx(printed, abs=0.5)


@pytest.mark.parametrize("restitution", (0.9, 0.8))
def test_table1_is_not_the_thermal_drag_of_mfix_21_3(restitution):
    """MFiX 21.3's R_diss (K = 0, dilute R0 at phi <= 0.1) does not give the paper's Table 1 at
    phi 0.1 (measured 484 and 392 against the printed 353 and 296): the paper's HCSt used a
    thermal drag with K Re_T; at phi 0.2, where the full R0 applies, it misses by 1-2%."""
    printed = TABLE1_RE5[(0.1, restitution)]
    assert hcst.frozen_time(0.1, restitution, 5.0, k_form="mfix_21_3") > 1.3 * printed
    assert hcst.frozen_time(0.2, restitution, 5.0, k_form="mfix_21_3") == pytest.approx(
        TABLE1_RE5[(0.2, restitution)], rel=0.025)


def test_frozen_time_reaches_frozen_reynolds():
    phi, e, re = 0.3, 0.8, 10.0
    t_inf = hcst.frozen_time(phi, e, re)
    y = hcst.temperature_ratio(t_inf, phi, e, re)
    assert re * math.sqrt(y) == pytest.approx(hcst.frozen_reynolds(phi), rel=1e-10)
    # starting below Re_Tinf: already frozen
    assert hcst.frozen_time(phi, e, 0.5 * hcst.frozen_reynolds(phi)) == 0.0


@pytest.mark.parametrize("phi", [0.1, 0.2, 0.3])
@pytest.mark.parametrize("rho_star", [100.0, 1000.0])
def test_frozen_reynolds_is_the_papers_freezing_criterion(phi, rho_star):
    """The paper's derivation of its eq. 3, solved numerically in SI numbers instead of using
    the eq.: the state freezes where the thermal speed c = sqrt(2T) times the viscous relaxation
    time tau_f = m/(3 pi mu_f d F*) equals the mean free path lambda = d/(6 sqrt2 phi chi);
    Re_T = rho_f d sqrt(T)/mu_f there. Tolerance 1e-10: the root finder's (xtol 1e-15)."""
    d, rho_f, mu_f = 1e-4, 1.2, 1.8e-5
    mass = rho_star * rho_f * math.pi * d**3 / 6.0
    tau_f = mass / (3.0 * math.pi * mu_f * d * hcst.beetstra_drag(phi, 0.0))
    free_path = d / (6.0 * math.sqrt(2.0) * phi * hcst.chi(phi))

    def excess(re_t):
        temperature = (re_t * mu_f / (rho_f * d)) ** 2
        return math.sqrt(2.0 * temperature) * tau_f / free_path - 1.0

    re_frozen = brentq(excess, 1e-8, 10.0, xtol=1e-15, rtol=1e-14)
    assert hcst.frozen_reynolds(phi, rho_star) == pytest.approx(re_frozen, rel=1e-10)


# --- argument checks ----------------------------------------------------------------------------

@pytest.mark.parametrize(
    ("func", "kwargs", "match"),
    [
        (hcst.chi, {"phi": 1.2}, "phi"),
        (hcst.a2, {"restitution": 0.0}, "restitution"),
        (hcst.temperature_ratio, {"t_star": 1.0, "phi": 0.2, "restitution": 0.9, "re_t0": -1},
         "re_t0"),
        (hcst.k_coefficient, {"phi": 0.2, "k_form": "nope"}, "k_form"),
    ],
)
def test_bad_arguments_are_named(func, kwargs, match):
    with pytest.raises(ValueError, match=match):
        func(**kwargs)
