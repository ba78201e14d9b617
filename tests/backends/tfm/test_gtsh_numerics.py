"""GTSH solver numerics: the staggered-grid operators, the drag-pressure projection, the initial
state and drift removal (fast; no closures involved except where named)."""

from __future__ import annotations

import numpy as np
import pytest

from hcsflow.backends.tfm.fields import InitialFields
from hcsflow.backends.tfm.gtsh import operators as op
from hcsflow.backends.tfm.gtsh.projection import PressureSolver, couple, project
from hcsflow.backends.tfm.gtsh.state import initial_state, remove_drift

N, H = 10, 0.8
X = (np.arange(N) + 0.5) * H  # cell centres; the +a faces sit at X + H/2
K = 2.0 * np.pi / (N * H)
K_EFF2 = (2.0 - 2.0 * np.cos(K * H)) / H**2  # the discrete Laplacian's eigenvalue of mode 1


def _random(shape, seed=0):
    return np.random.default_rng(seed).normal(size=shape)


def test_stress_divergence_and_dissipation_are_discrete_adjoints():
    # sum_faces u . div(tau) = -sum_cells tau : grad u for constant coefficients: the viscous
    # work of the momentum equation is exactly the heating of the energy equation
    u = _random((3, N, N, N))
    mu = np.full((N, N, N), 0.37)
    lam = np.full((N, N, N), -0.11)  # lambda - 2 eta/3 may be negative
    div = np.empty((N, N, N))
    op.cell_divergence(u, H, div)
    out = np.empty_like(u)
    op.stress_divergence(u, mu, lam, div, H, out)
    heat = np.empty((N, N, N))
    op.viscous_dissipation(u, mu, lam, H, heat)
    assert np.sum(u * out) == pytest.approx(-np.sum(heat), rel=1e-12)
    assert np.all(heat >= 0.0)


@pytest.mark.parametrize("component", [0, 1, 2])
def test_stress_divergence_of_transverse_and_longitudinal_waves(component):
    mu, lam = 0.3, 0.05
    mu_f, lam_f = np.full((N, N, N), mu), np.full((N, N, N), lam)
    shape = [1, 1, 1]
    other = (component + 1) % 3
    # transverse: u_c = sin(k x_other) -> div tau = -mu k_eff^2 u
    u = np.zeros((3, N, N, N))
    shape[other] = N
    u[component] = np.sin(K * X).reshape(shape)
    div = np.empty((N, N, N))
    op.cell_divergence(u, H, div)
    out = np.empty_like(u)
    op.stress_divergence(u, mu_f, lam_f, div, H, out)
    np.testing.assert_allclose(out[component], -mu * K_EFF2 * u[component], atol=1e-12)
    assert np.abs(np.delete(out, component, axis=0)).max() < 1e-12
    # longitudinal: u_c = sin(k (x_c + h/2)) on its faces -> -(2 mu + lam) k_eff^2 u
    u = np.zeros((3, N, N, N))
    shape = [1, 1, 1]
    shape[component] = N
    u[component] = np.sin(K * (X + H / 2)).reshape(shape)
    op.cell_divergence(u, H, div)
    op.stress_divergence(u, mu_f, lam_f, div, H, out)
    np.testing.assert_allclose(out[component], -(2 * mu + lam) * K_EFF2 * u[component],
                               atol=1e-12)


def test_advection_is_first_order_upwind():
    # a uniform mass flux along +y (and -z) advects u_x: inflow from the -y (+z) neighbour
    u = _random((3, N, N, N), 1)
    flux = np.zeros((3, N, N, N))
    flux[1] = 0.5
    flux[2] = -0.25
    out = np.empty_like(u)
    op.advection(u, flux, H, out)
    for a in range(3):
        ref = (0.5 * (u[a] - np.roll(u[a], 1, axis=1))
               + 0.25 * (u[a] - np.roll(u[a], -1, axis=2))) / H
        np.testing.assert_allclose(out[a], ref, atol=1e-13)
    uniform = np.ones_like(u)
    op.advection(uniform, _random((3, N, N, N), 2), H, out)
    assert np.abs(out).max() < 1e-13  # a uniform field is not changed


def test_projection_makes_the_mixture_flux_divergence_free_and_solves_each_face():
    rng = np.random.default_rng(3)
    phi = 0.15 + 0.2 * rng.random((N, N, N))
    phi_m = np.empty((3, N, N, N))
    op.face_mean(phi, phi_m)
    us_star, ug_star = rng.normal(size=(2, 3, N, N, N))
    phi_t = np.empty_like(phi_m)
    op.face_upwind(phi, us_star, phi_t)
    beta = 0.003 + 0.01 * rng.random((3, N, N, N))
    rho_g, dt = 1e-3, 0.02
    solver = PressureSolver(N, H, 1e-11)
    u_s, u_g, p = project(couple(us_star, ug_star, phi_m, phi_t, beta, rho_g, dt), solver,
                          np.zeros((N, N, N)))
    div = np.empty((N, N, N))
    op.cell_divergence(phi_t * u_s + (1 - phi_t) * u_g, H, div)
    scale = np.abs(us_star).max() / H
    assert np.abs(div).max() < 1e-9 * scale
    assert solver.last_iterations < 30  # the FFT preconditioner does its job
    # every face satisfies both momentum equations with the implicit drag
    gp = np.empty((3, N, N, N))
    op.face_gradient(p, H, gp)
    res_s = phi_m / dt * (u_s - us_star) + phi_m * gp - beta * (u_g - u_s)
    res_g = rho_g * (1 - phi_m) / dt * (u_g - ug_star) + (1 - phi_m) * gp + beta * (u_g - u_s)
    assert np.abs(res_s).max() < 1e-10 and np.abs(res_g).max() < 1e-10


def test_initial_state_keeps_the_momentum_and_drift_removal_zeroes_it():
    rng = np.random.default_rng(4)
    phi = 0.1 + 0.3 * rng.random((N, N, N))
    vel = rng.normal(size=(3, N, N, N)) + np.array([0.3, -0.2, 0.1])[:, None, None, None]
    state = initial_state(InitialFields(phi, vel, 1.0 + rng.random((N, N, N)), "test"))
    face_mom, _ = state.mean_momentum(1e-3)
    np.testing.assert_allclose(face_mom, np.mean(phi * vel, axis=(1, 2, 3)), rtol=1e-12)
    assert np.abs(state.u_g).max() == 0.0
    state.u_g += np.array([0.05, 0.0, -0.02])[:, None, None, None]
    removed_s, removed_g = remove_drift(state, 1e-3)
    np.testing.assert_allclose(removed_s, face_mom, rtol=1e-12)
    solids, gas = state.mean_momentum(1e-3)
    assert np.abs(solids).max() < 1e-15 and np.abs(gas).max() < 1e-18
    with pytest.raises(ValueError, match="Theta > 0"):
        initial_state(InitialFields(phi, vel, np.zeros((N, N, N)), "test"))


def test_solids_volume_is_conserved_to_round_off_through_a_clustering_run():
    """The finite-volume solids balance conserves the total solids volume: the shared particle
    state of phi 0.3, L* 12 filtered onto cells of 1 d (e 0.8, Re_T0 5: the default study's KT-TFM,
    which clusters there) advanced to t* 30, through the filtered field's decay and the growth
    after it (dphi_max from 0.12 down to a minimum near t* 13 and up again), with drift removal
    and adaptive steps: sum(phi) h^3 equal to its start within 1e-12 relative at every output."""
    from hcsflow.backends.tfm.fields import load_initial_fields
    from hcsflow.backends.tfm.gtsh.run import advance_to, model_constants, numerics
    from hcsflow.backends.tfm.gtsh.stepping import Stepper
    from hcsflow.backends.tfm.settings import TfmSettings
    from hcsflow.case import RunCase

    case = RunCase(0.3, 0.8, 5.0, 12.0, 30.0, seed=2026)
    settings = TfmSettings()
    state = initial_state(load_initial_fields("particles", case, settings))
    stepper = Stepper(state.n, model_constants(case, settings), numerics(case, settings))
    total0 = float(state.phi.sum())
    spreads = []
    for t in (5.0, 15.0, 30.0):
        state, _ = advance_to(state, stepper, t)
        remove_drift(state, 1.0 / case.rho_star)
        assert float(state.phi.sum()) == pytest.approx(total0, rel=1e-12), t
        spreads.append(float((state.phi.max() - state.phi.min()) / case.phi))
    assert spreads[2] > spreads[1]  # it has started to cluster, and the volume still holds
