"""Tests of hcsflow.theory against direct integration, limits and hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hcsflow import theory

CONDITIONS = [(p, e, r) for p in (0.1, 0.2, 0.3) for e in (0.9, 0.8) for r in (5.0, 10.0, 30.0)]


def test_chi_carnahan_starling_values():
    # (1 - phi/2)/(1 - phi)^3 by hand: phi = 0.2 -> 0.9/0.512
    assert theory.chi(0.2) == pytest.approx(0.9 / 0.512, rel=1e-15)
    assert theory.chi(0.3) == pytest.approx(0.85 / 0.343, rel=1e-15)
    np.testing.assert_allclose(theory.chi(np.array([0.2, 0.3])), [0.9 / 0.512, 0.85 / 0.343])


def test_a2_value_at_e09():
    # physics reference: about -0.0146 at e = 0.9; 16*0.1*(1-1.62)/(81-15.3+30*0.81*0.1)
    assert theory.a2(0.9) == pytest.approx(16 * 0.1 * (1 - 1.62) / (81 - 15.3 + 2.43), rel=1e-14)
    assert theory.a2(0.9) == pytest.approx(-0.0146, abs=5e-5)
    assert theory.a2(1.0) == 0.0


def test_beetstra_stokes_limit_and_dilute_limit():
    # F(phi, 0) = 10 phi/(1-phi)^2 + (1-phi)^2 (1 + 1.5 sqrt(phi)); F -> 1 as phi -> 0
    phi = 0.2
    assert theory.beetstra_drag(phi, 0.0) == pytest.approx(
        10 * 0.2 / 0.64 + 0.64 * (1 + 1.5 * math.sqrt(0.2)), rel=1e-15)
    assert theory.beetstra_drag(1e-10, 0.0) == pytest.approx(1.0, abs=1e-4)
    # drag grows with Re
    assert theory.beetstra_drag(phi, 10.0) > theory.beetstra_drag(phi, 1.0) > theory.beetstra_drag(
        phi, 0.0)


@pytest.mark.parametrize("k_form", theory.K_FORMS)
def test_r_diss_is_r0_plus_k_re(k_form):
    phi, re_t = 0.25, 3.0
    assert theory.r_diss(phi, re_t, k_form) == pytest.approx(
        theory.r0(phi) + theory.k_coefficient(phi, k_form) * re_t, rel=1e-15)
    # the two K forms agree within ~10% at phi = 0.2 (both fits of the same LB data)
    assert theory.k_coefficient(0.2, "mfix") == pytest.approx(
        theory.k_coefficient(0.2, "mfix_exa"), rel=0.1)


@pytest.mark.parametrize(("phi", "restitution", "re_t0"), CONDITIONS)
@pytest.mark.parametrize("k_form", theory.K_FORMS)
def test_closed_form_matches_ode_integration(phi, restitution, re_t0, k_form):
    """y(t*) closed form against dT/dt = -zeta T - (2 gamma/m) T integrated directly, to 1e-8."""
    rho_star = 1000.0
    a_c = theory.haff_coefficient(phi, restitution)
    r0 = theory.r0(phi)
    k = theory.k_coefficient(phi, k_form)

    def rhs(_t, y):
        re_t = re_t0 * math.sqrt(max(y[0], 0.0))
        zeta = a_c * math.sqrt(max(y[0], 0.0))
        drag = 36.0 * (r0 + k * re_t) / (rho_star * re_t0)
        return [-(zeta + drag) * y[0]]

    t_eval = np.array([0.5, 5.0, 20.0, 100.0, 200.0, 400.0])
    sol = solve_ivp(rhs, (0.0, t_eval[-1]), [1.0], t_eval=t_eval, method="DOP853",
                    rtol=1e-13, atol=1e-20)
    closed = theory.temperature_ratio(t_eval, phi, restitution, re_t0, rho_star, k_form)
    np.testing.assert_allclose(closed, sol.y[0], rtol=1e-8)


@pytest.mark.parametrize(("phi", "restitution"), [(0.1, 0.9), (0.2, 0.9), (0.3, 0.8)])
def test_granular_haff_limit(phi, restitution):
    """rho* -> infinity: the gas-solid HCSt tends to Haff's law y = (1 + A t*/2)^-2."""
    t = np.linspace(0.0, 50.0, 11)
    haff = theory.haff_temperature_ratio(t, phi, restitution)
    gas = theory.temperature_ratio(t, phi, restitution, 5.0, rho_star=1e12)
    np.testing.assert_allclose(gas, haff, rtol=1e-7)
    # and the gas only ever cools it faster
    assert np.all(theory.temperature_ratio(t[1:], phi, restitution, 5.0) < haff[1:])


def test_frozen_time_issue_value():
    # Table 1, phi 0.2, e 0.9, Re_T0 5: printed 223
    assert theory.frozen_time(0.2, 0.9, 5) == pytest.approx(223.0, rel=0.005)


def test_frozen_time_reaches_frozen_reynolds():
    phi, e, re = 0.3, 0.8, 10.0
    t_inf = theory.frozen_time(phi, e, re)
    y = theory.temperature_ratio(t_inf, phi, e, re)
    assert re * math.sqrt(y) == pytest.approx(theory.frozen_reynolds(phi), rel=1e-10)
    # starting below Re_Tinf: already frozen
    assert theory.frozen_time(phi, e, 0.5 * theory.frozen_reynolds(phi)) == 0.0


def test_frozen_reynolds_formula():
    phi = 0.2
    expected = 3 * theory.beetstra_drag(phi, 0) / (2 * phi * theory.chi(phi) * 1000.0)
    assert theory.frozen_reynolds(phi) == pytest.approx(expected, rel=1e-15)


def test_dem_parameters_hand_computed():
    """Paper eqs. 1-2 at phi = 0.2, e = 0.9 in d = rho_s = T0 = 1 units, by hand."""
    p = theory.dem_parameters(0.2, 0.9)
    chi = 0.9 / 0.512
    tau = 1.0 / (24 * 0.2 * chi) * math.sqrt(math.pi)  # = 0.2100686...
    assert p.tau_coll == pytest.approx(0.21006860455, rel=1e-10)
    assert p.tau_coll == pytest.approx(tau, rel=1e-15)
    assert p.dt_coll == pytest.approx(tau / 10, rel=1e-15)
    m_eff = math.pi / 12
    assert p.m_eff == pytest.approx(m_eff, rel=1e-15)
    ln_e = math.log(0.9)
    assert p.k_n == pytest.approx(m_eff * (math.pi**2 + ln_e**2) / (tau / 10) ** 2, rel=1e-14)
    assert p.k_n == pytest.approx(5861.844, rel=1e-6)  # 0.2618*9.8807/0.021007^2
    assert p.gamma_n == pytest.approx(2 * m_eff * -ln_e / (tau / 10), rel=1e-14)
    assert p.gamman_per_mass == pytest.approx(2 * -ln_e / (tau / 10), rel=1e-14)
    assert p.dt_cfd == p.dt_coll
    assert p.dt_dem == pytest.approx(p.dt_coll / 20, rel=1e-15)


@pytest.mark.parametrize(("phi", "restitution"), [(0.2, 0.9), (0.3, 0.8), (0.1, 0.5)])
def test_spring_dashpot_contact_gives_restitution_and_duration(phi, restitution):
    """Integrate one binary contact m_eff x'' = -k x - gamma x': e and dt_coll come out."""
    p = theory.dem_parameters(phi, restitution)

    def rhs(_t, s):
        return [s[1], (-p.k_n * s[0] - p.gamma_n * s[1]) / p.m_eff]

    def leave(_t, s):
        return s[0]

    leave.terminal, leave.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 10 * p.dt_coll), [0.0, 1.0], events=leave, rtol=1e-12,
                    atol=1e-14, first_step=1e-9, max_step=p.dt_coll / 200)
    t_out, v_out = sol.t_events[0][0], sol.y_events[0][0][1]
    assert -v_out == pytest.approx(restitution, rel=1e-8)
    assert t_out == pytest.approx(p.dt_coll, rel=1e-8)


@pytest.mark.parametrize("re_t0", [1.0, 5.0, 30.0])
@pytest.mark.parametrize("rho_star", [100.0, 1000.0])
def test_unit_systems_keep_the_dimensionless_groups(re_t0, rho_star):
    for units in (theory.lj_units(re_t0, rho_star), theory.si_units(re_t0, rho_star)):
        re = units.gas_density * units.length * units.velocity / units.gas_viscosity
        assert re == pytest.approx(re_t0, rel=1e-13)
        assert units.density / units.gas_density == pytest.approx(rho_star, rel=1e-13)
        for dim in ("length", "time", "velocity", "temperature", "mass", "force", "viscosity",
                    "stiffness", "damping", "pressure", "density"):
            x = np.array([0.3, 7.0])
            np.testing.assert_allclose(units.from_solver(units.to_solver(x, dim), dim), x,
                                       rtol=1e-14)
        # viscosity in solver units equals the nondimensional mu_f = 1/(rho* Re_T0) scaled
        assert units.from_solver(units.gas_viscosity, "viscosity") == pytest.approx(
            1.0 / (rho_star * re_t0), rel=1e-13)


def test_si_units_documented_choice():
    u = theory.si_units(5.0)
    assert u.velocity == pytest.approx(5.0 * 1.8e-5 / (1.2 * 1e-4), rel=1e-14)  # 0.75 m/s
    assert u.density == pytest.approx(1200.0)
    assert u.time == pytest.approx(1e-4 / 0.75)


def test_dem_stiffness_maps_between_unit_systems():
    """k_n computed in SI equals the nondimensional k_n scaled by rho_s d sqrt(T0)^2."""
    u = theory.si_units(5.0)
    nd = theory.dem_parameters(0.2, 0.9)
    si = theory.dem_parameters(0.2, 0.9, diameter=u.length, density=u.density, t0=u.temperature)
    assert si.k_n == pytest.approx(u.to_solver(nd.k_n, "stiffness"), rel=1e-12)
    assert si.dt_dem == pytest.approx(u.to_solver(nd.dt_dem, "time"), rel=1e-12)
    assert si.gamma_n == pytest.approx(u.to_solver(nd.gamma_n, "damping"), rel=1e-12)


@pytest.mark.parametrize(
    ("func", "kwargs", "match"),
    [
        (theory.chi, {"phi": 1.2}, "phi"),
        (theory.a2, {"restitution": 0.0}, "restitution"),
        (theory.temperature_ratio, {"t_star": 1.0, "phi": 0.2, "restitution": 0.9, "re_t0": -1},
         "re_t0"),
        (theory.k_coefficient, {"phi": 0.2, "k_form": "nope"}, "k_form"),
        (theory.dem_parameters, {"phi": 0.2, "restitution": 1.5}, "restitution"),
    ],
)
def test_bad_arguments_are_named(func, kwargs, match):
    with pytest.raises(ValueError, match=match):
        func(**kwargs)


@pytest.mark.parametrize("thermal_drag", [False, True])
def test_drag_step_ratio(thermal_drag):
    """dt_cfd/tau_p = 18 dt_coll R/(rho* Re_T0) (m = pi/6, gamma = 3 pi mu_f R); phi 0.2,
    Re_T0 5: R = (1-phi) F(phi, 0) = 3.3555, or R_diss(0.2, 5) = 6.6046 with the thermal drag."""
    r = 6.6046 if thermal_drag else 3.3555
    dt_coll = theory.dem_parameters(0.2, 0.9).dt_coll
    assert theory.drag_step_ratio(0.2, 0.9, 5.0, 1000.0, thermal_drag=thermal_drag) == (
        pytest.approx(18.0 * dt_coll * r / 5000.0, rel=1e-4))
