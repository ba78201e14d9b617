"""KT-TFM closures: the GTSH thermal-drag schedule and the ``Sp`` that gives it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from hcsflow.backends.tfm.closures import (
    openfoam_collision_coefficient,
    thermal_drag_schedule,
)
from hcsflow.backends.tfm.settings import TfmSettings
from hcsflow.kinetic import hcst

PHI, E, RE = 0.2, 0.9, 5.0


def test_schedule_segment_means_are_exact_averages_of_sqrt_y(hcs_case):
    settings = TfmSettings()
    segments = thermal_drag_schedule(hcs_case, settings)
    assert segments[0].t_start == 0.0 and segments[-1].t_stop == hcs_case.t_end
    coef = hcst.hcst_coefficients(PHI, E, RE)
    k = float(hcst.k_coefficient(PHI))
    inertial = 36.0 * k / 1000.0 + openfoam_collision_coefficient(PHI, E) * 3.0 * float(
    hcst.a2(E)) / 16.0
    for seg in segments[::5]:
        mean, _ = quad(lambda t: math.sqrt(hcst.temperature_ratio(t, PHI, E, RE)),
                       seg.t_start, seg.t_stop, epsabs=1e-14, epsrel=1e-12)
        mean /= seg.t_stop - seg.t_start
        # closed-form integral against adaptive quadrature: both at round-off level
        assert seg.rate == pytest.approx(coef.B + inertial * mean, rel=1e-10)
    # every segment spans at most the requested change of sqrt(y) (1%)
    for seg in segments[:-1]:
        ratio = math.sqrt(hcst.temperature_ratio(seg.t_start, PHI, E, RE)
                          / hcst.temperature_ratio(seg.t_stop, PHI, E, RE))
        assert ratio == pytest.approx(1.0 + settings.schedule_tolerance, rel=1e-9)


def test_corrected_openfoam_uniform_model_follows_gtsh_closed_form(hcs_case):
    """OpenFOAM's uniform Theta equation with the schedule: dy/dt* = -A_c0 y^1.5 - B'(t) y.

    Integrated to 1e-11 with an ODE solver, it must reproduce the GTSH closed form up to the
    piecewise-constant schedule error (K part, 1% steps in sqrt(y): measured 2e-5).
    """
    segments = thermal_drag_schedule(hcs_case, TfmSettings())
    a_c0 = openfoam_collision_coefficient(PHI, E)
    starts = np.array([s.t_start for s in segments])
    rates = np.array([s.rate for s in segments])

    def rhs(t, y):
        i = min(int(np.searchsorted(starts, t, side="right")) - 1, len(rates) - 1)
        return -a_c0 * y**1.5 - rates[i] * y

    sol = solve_ivp(rhs, (0.0, 20.0), [1.0], t_eval=[5.0, 10.0, 20.0], rtol=1e-11, atol=1e-13,
                    max_step=0.01)
    exact = hcst.temperature_ratio(sol.t, PHI, E, RE)
    np.testing.assert_allclose(sol.y[0], exact, rtol=2e-4)


def test_sp_in_openfoams_theta_equation_follows_gtsh_closed_form(hcs_case):
    """The schedule's ``Sp`` in OpenFOAM's own Theta equation of a uniform state, in SI units:

    ``1.5 phi rho_s dTheta/dt = -gamma_c Theta - 3 beta Theta + Sp(t) Theta``, with
    ``gamma_c = 12 (1-e^2) phi^2 rho_s g0 sqrt(Theta)/(d sqrt(pi))`` (kineticTheory's
    ``gammaCoeff``, ``g0`` Carnahan-Starling) and ``beta`` v1912's Beetstra ``K = 0.75 CdRe
    mu_f phi/d^2``, ``CdRe = 24 (1-phi) F0`` at zero slip (``F1`` is proportional to the slip
    Reynolds number, 0 here), all written from OpenFOAM's expressions and the settings' SI gas
    and diameter, not from hcsflow's rates per t*. Integrated segment by segment (``Sp``
    constant on each) to 1e-12, ``Theta/T0`` must follow the GTSH HCSt closed form.

    Tolerance: the one approximation is the piecewise-constant damping. Within a segment
    ``sqrt(y)`` changes by at most ``tol = schedule_tolerance`` (relative) and the segment's
    rate uses its exact mean, so the rate is off by ``c (<sqrt(y)> - sqrt(y))``, ``c`` the
    inertial coefficient (< A), which averages to zero over the segment; its integral, the error
    of ``ln y``, peaks at ``c sqrt(y) tol D/8`` over a segment of length
    ``D = 2 tol/(A sqrt(y) + B)``, i.e. below ``tol^2/4``, and returns to zero at the segment's
    end up to second order. So ``rtol = tol^2/4 = 2.5e-5`` (measured 1.3e-6 at most, 5e-7 at the
    segment ends; both fall by 4 when ``tol`` halves). A wrong unit, sign or factor of ``Sp`` is
    an O(1) error; a schedule without the Sonine factor ``3 a2/16`` is off by 4e-3.
    """
    settings = TfmSettings()
    phi, e = hcs_case.phi, hcs_case.restitution
    d, rho_f, mu_f = settings.diameter, settings.gas_density, settings.gas_viscosity
    rho_s = hcs_case.rho_star * rho_f
    sqrt_t0 = hcs_case.re_t0 * mu_f / (rho_f * d)  # Re_T0 = rho_f d sqrt(T0)/mu_f
    t_unit = d / sqrt_t0  # t* = t sqrt(T0)/d
    g0 = 1 / (1 - phi) + 3 * phi / (2 * (1 - phi) ** 2) + phi**2 / (2 * (1 - phi) ** 3)
    f0 = 10 * phi / (1 - phi) ** 2 + (1 - phi) ** 2 * (1 + 1.5 * math.sqrt(phi))
    beta = 0.75 * 24 * (1 - phi) * f0 * mu_f / d**2 * phi

    segments = thermal_drag_schedule(hcs_case, settings)
    assert segments[0].t_start == 0.0 and segments[-1].t_stop == hcs_case.t_end
    theta = sqrt_t0**2
    t_star, y = [], []
    for seg in segments:
        def rhs(t, th, sp=seg.sp):
            gamma_c = 12 * (1 - e**2) * phi**2 * rho_s * g0 * np.sqrt(th) / (d * math.sqrt(math.pi))
            return (-gamma_c * th - 3 * beta * th + sp * th) / (1.5 * phi * rho_s)

        t_eval = np.linspace(seg.t_start, seg.t_stop, 9)[1:] * t_unit
        sol = solve_ivp(rhs, (seg.t_start * t_unit, seg.t_stop * t_unit), [theta],
                        t_eval=t_eval, method="DOP853", rtol=1e-12, atol=1e-14 * sqrt_t0**2)
        assert sol.success
        theta = sol.y[0, -1]
        t_star.extend(sol.t / t_unit)
        y.extend(sol.y[0] / sqrt_t0**2)
    exact = hcst.temperature_ratio(np.array(t_star), phi, e, hcs_case.re_t0, hcs_case.rho_star)
    assert t_star[-1] == pytest.approx(hcs_case.t_end, rel=1e-12)
    np.testing.assert_allclose(y, exact, rtol=settings.schedule_tolerance**2 / 4, atol=0)
