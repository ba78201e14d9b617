"""CFD-DEM gas (``gas``): the compiled drag laws against hcsflow.kinetic.hcst, the thermal drag of a
uniform motion and of a Maxwellian, and the momentum balance of one coupling step."""

from __future__ import annotations

import numpy as np
import pytest

from hcsflow.backends.cfd_dem.gas import PeriodicGas
from hcsflow.kinetic import hcst

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


@pytest.mark.parametrize("phi", [0.05, 0.2, 0.45])
@pytest.mark.parametrize("re", [0.0, 1e-3, 0.7, 20.0])
def test_compiled_beetstra_matches_theory(phi, re):
    """The gas kernel's compiled Beetstra law is the same law as hcsflow.kinetic.hcst's
    (round-off): the twin is held equal here; the law itself is checked against the DNS's drag
    of fixed random arrays in tests/backends/dns/test_validate.py."""
    from hcsflow.backends.cfd_dem.gas import _beetstra

    assert _beetstra(phi, re) == pytest.approx(hcst.beetstra_drag(phi, re), rel=1e-12)


@pytest.mark.parametrize("phi", [0.05, 0.2, 0.45])
@pytest.mark.parametrize("re_t", [0.0, 0.7, 20.0])
@pytest.mark.parametrize("k_form", ["mfix_exa", "sqrt_phi"])
def test_compiled_r_diss_matches_theory(phi, re_t, k_form):
    from hcsflow.backends.cfd_dem.gas import _r_diss

    assert _r_diss(phi, re_t, k_form == "mfix_exa", np.log(0.02)) == pytest.approx(
        hcst.r_diss(phi, re_t, k_form=k_form, eps_m=0.02), rel=1e-12)


def _initial_cloud():
    """The shared initial state of phi 0.2, L* 20 (3056 spheres, no overlaps, T = 1)."""
    from hcsflow.initial import initial_state_dataset

    ds = initial_state_dataset(0.2, 20.0, 1)
    return ds["position"].values, ds["velocity"].values, float(ds.attrs["phi_realised"])


def test_thermal_drag_leaves_a_uniform_motion_to_the_mean_drag():
    """All particles moving together (no velocity relative to the neighbours): the same force
    with and without the thermal drag, to round-off."""
    x, _, _ = _initial_cloud()
    v = np.tile([0.3, -0.1, 0.2], (x.shape[0], 1))
    forces = []
    for mode in ("none", "wylie"):
        gas = PeriodicGas(20.0, 10, 1e-3, 2e-4, 0.02, thermal_drag=mode)
        f = np.empty_like(v)
        gas.couple(x, v, f)
        forces.append(f)
    np.testing.assert_allclose(forces[1], forces[0], rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("re_t", [0.05, 5.0])
def test_thermal_drag_dissipates_a_maxwellian_at_r_diss(re_t):
    """Initial state (T = 1, Maxwellian), gas at rest: the power of the drag, -sum F.v, is
    3 pi mu_f R_diss(phi, Re_T) sum |v|^2 within 5% (measured +2%/+3%: the local solids
    fraction varies about phi, and the neighbours' mean velocity adds noise to each
    particle's Re); without the thermal drag it is the mean drag's, well below R_diss."""
    x, v, phi = _initial_cloud()
    rho_f = 1e-3
    mu_f = rho_f / re_t
    rate = {}
    for mode in ("none", "wylie"):
        gas = PeriodicGas(20.0, 10, rho_f, mu_f, 1e-4, thermal_drag=mode)
        f = np.empty_like(v)
        gas.couple(x, v, f)
        rate[mode] = -np.sum(f * v) / (3.0 * np.pi * mu_f * np.sum(v * v))
    r_diss = hcst.r_diss(phi, re_t)
    assert rate["wylie"] == pytest.approx(r_diss, rel=0.05)
    assert rate["none"] < 0.9 * r_diss


@pytest.mark.parametrize("viscous_stress", ["laplacian", "volume_averaged"])
@pytest.mark.parametrize("pressure_force", [True, False])
@pytest.mark.parametrize(("thermal_drag", "kernel"), [("none", "trilinear"),
                                                      ("wylie", "trilinear"),
                                                      ("none", "gaussian"), ("none", "cell"),
                                                      ("wylie", "cell")])
def test_gas_coupling_conserves_momentum_exactly(thermal_drag, kernel, pressure_force,
                                                viscous_stress):
    """A gas coupling step: sum of particle force impulses (drag, thermal drag and the
    pressure-gradient force of the previous projection) = -(gas momentum change), 1e-13, with
    either kernel (the Gaussian's deposit and interpolation are adjoint)."""
    rng = np.random.default_rng(3)
    gas = PeriodicGas(6.0, 6 if kernel == "gaussian" else 3, 1e-3, 2e-4, 0.02,
                      thermal_drag=thermal_drag, pressure_force=pressure_force,
                      kernel=kernel, kernel_width=2.0, viscous_stress=viscous_stress)
    gas.j[...] = rng.normal(0, 0.05, gas.j.shape)
    x = rng.uniform(-1, 7, (80, 3))
    v = rng.normal(0, 1, (80, 3))
    force = np.empty_like(v)
    gas.couple(x, v, force)  # leaves the pressure gradient of its projection
    assert (np.abs(gas.grad_p).max() > 0.0) == pressure_force
    before = gas.momentum()
    gas.couple(x + 0.01 * v, v, force)
    impulse = force.sum(axis=0) * gas.dt
    np.testing.assert_allclose(gas.momentum() - before, -impulse, atol=1e-13 * np.abs(v).sum())


def _lattice_suspension(pressure_force: bool, gradient: float) -> tuple:
    """Spheres at rest, one at each cell centre of a 4^3 grid of cells of side 2 d
    (phi = (pi/6)/8 in every cell), driven by a mean pressure gradient G along x, to steady
    state; returns (gas velocity at the particles, gamma of a particle, phi, the gas)."""
    n, h = 4, 2.0
    rho_f, mu_f = 1e-3, 2e-4  # rho* = 1000, Re_T0 = 5
    gas = PeriodicGas(n * h, n, rho_f, mu_f, 0.02, pressure_force=pressure_force,
                      mean_pressure_gradient=[gradient, 0.0, 0.0])
    centres = (np.arange(n) + 0.5) * h
    x = np.stack(np.meshgrid(centres, centres, centres, indexing="ij"), -1).reshape(-1, 3)
    v = np.zeros_like(x)
    force = np.empty_like(v)
    previous = None
    for _ in range(3000):
        gas.couple(x, v, force)
        if previous is not None and np.allclose(force, previous, rtol=1e-13, atol=0.0):
            break
        previous = force.copy()
    else:
        raise AssertionError("no steady state in 3000 coupling steps")
    return gas.u[0].mean(), gas, (np.pi / 6.0) / h**3, force


@pytest.mark.parametrize("gradient", [1e-4, 1e-2])
def test_steady_slip_follows_the_drag_law_with_the_buoyancy_term(gradient):
    """A fixed array under a mean pressure gradient G: with the pressure-gradient force, each
    sphere carries V_p G itself (buoyancy), so its drag is the rest of its share of the
    mixture's load, 3 pi mu_f d (1-phi) F(phi, Re) u = G V_p (1-phi)/phi, Re = (1-phi) rho_f
    d u/mu_f (F: Beetstra, hcsflow.kinetic.hcst); without the force the drag carries all of it,
    G V_p/phi. Steady state to round-off, F from the independent implementation in theory:
    relative 1e-9. The second G reaches Re ~ 1, where F depends on the slip."""
    v_p = np.pi / 6.0
    for pressure_force, load in ((True, 1.0), (False, None)):
        u, gas, phi, force = _lattice_suspension(pressure_force, gradient)
        eps = 1.0 - phi
        re = eps * gas.rho_f * u / gas.mu_f
        drag = 3.0 * np.pi * gas.mu_f * eps * hcst.beetstra_drag(phi, re) * u
        share = gradient * v_p / phi  # the mixture's load per sphere
        expected = share * eps if load else share
        assert drag == pytest.approx(expected, rel=1e-9)
        # every sphere feels the same total force, drag plus V_p G with the force on
        total = force[:, 0]
        np.testing.assert_allclose(total, expected + (v_p * gradient if load else 0.0),
                                   rtol=1e-9)
        assert np.allclose(force[:, 1:], 0.0, atol=1e-12 * abs(total).max())


def _one_particle_phi(h: float, kernel: str, width: float = 3.0, box: float = 12.0):
    """One sphere at rest at the box centre (off the cell centres): the solids fraction field
    it deposits and the solids fraction it sees, after one coupling step."""
    n = int(round(box / h))
    gas = PeriodicGas(box, n, 1e-3, 2e-4, 0.02, kernel=kernel, kernel_width=width)
    x = np.array([[0.5 * box + 0.13, 0.5 * box - 0.21, 0.5 * box + 0.07]])
    gas.couple(x, np.zeros((1, 3)), np.empty((1, 3)))
    return gas, x[0]


@pytest.mark.parametrize("h", [0.5, 1.0])
def test_gaussian_kernel_has_its_stated_width_whatever_the_grid(h):
    """The deposit of one sphere with the Gaussian kernel of FWHM 3 d: per axis, its variance
    about the sphere is sigma^2 (sigma = FWHM/(2 sqrt(2 ln 2)) = 1.274 d, the filter's) plus
    the trilinear weights' own a(1-a) h^2 (a the sphere's offset from a cell centre, in cells),
    and it holds the sphere's volume: the kernel's width is set in d, the cell adds only its
    trilinear part (relative 1e-3 on cells of 1 and 0.5 d; the tails wrap round the box of
    12 d at 1e-5). The trilinear kernel's variance is a(1-a) h^2 alone; on cells of 0.5 d it
    piles one sphere into a cell at phi 1.9 and the gas refuses it."""
    sigma = 3.0 / (2.0 * np.sqrt(2.0 * np.log(2.0)))
    if h < 1.0:
        with pytest.raises(FloatingPointError, match="raise cell_size"):
            _one_particle_phi(h, "trilinear")
    for kernel, filter_var in (("gaussian", sigma**2), ("trilinear", 0.0))[:2 if h >= 1 else 1]:
        gas, x = _one_particle_phi(h, kernel)
        phi = gas.phi
        assert phi.sum() * gas.cell_volume == pytest.approx(np.pi / 6.0, rel=1e-12)
        centres = (np.arange(gas.n) + 0.5) * gas.h
        for axis in range(3):
            profile = phi.sum(axis=tuple(a for a in range(3) if a != axis))
            d = centres - x[axis]
            mean = np.sum(profile * d) / profile.sum()
            var = np.sum(profile * (d - mean) ** 2) / profile.sum()
            offset = x[axis] / gas.h - 0.5
            a = offset - np.floor(offset)
            assert abs(mean) < 1e-3 * h
            assert var == pytest.approx(filter_var + a * (1 - a) * gas.h**2, rel=1e-3), (
                kernel, axis)


def test_volume_averaged_stress_against_closed_forms():
    """div(eps tau) - mu lap(eps u), tau = mu (grad u + grad u^T - (2/3) div u I), on single
    Fourier modes where it is known by hand (box 8, 8 cells, k = 2 pi/8; relative 1e-12):
    uniform eps 0.8 and a compression u = A sin(kx) x: eps mu (-(4/3) k^2 + k^2) A sin(kx) =
    -(1/3) eps mu k^2 u (the bulk part the Laplacian lacks); a shear u = A sin(kx) y: 0 (the
    Laplacian is exact); a uniform u = U in eps = 1 - 0.1 sin(kx): div(eps tau) = 0, so the
    difference is -mu U lap(eps) = -0.1 mu k^2 sin(kx) U (the Laplacian's spurious stress)."""
    gas = PeriodicGas(8.0, 8, 1e-3, 2e-4, 0.02, viscous_stress="volume_averaged")
    x = (np.arange(8) + 0.5) * 1.0
    k = 2.0 * np.pi / 8.0
    s = np.broadcast_to(np.sin(k * x)[:, None, None], (8, 8, 8))
    mu, a = gas.mu_f, 0.03
    eps = np.full((8, 8, 8), 0.8)
    u = np.zeros((3, 8, 8, 8))
    u[0] = a * s
    got = gas.stress_correction(eps * u, eps)
    np.testing.assert_allclose(got[0], -(1.0 / 3.0) * 0.8 * mu * k**2 * a * s,
                               atol=1e-12 * mu * k**2 * a)
    assert np.abs(got[1:]).max() < 1e-12 * mu * k**2 * a
    u = np.zeros((3, 8, 8, 8))
    u[1] = a * s
    assert np.abs(gas.stress_correction(eps * u, eps)).max() < 1e-12 * mu * k**2 * a
    eps = 1.0 - 0.1 * s
    big_u = np.array([0.02, -0.01, 0.005])
    got = gas.stress_correction(eps[None] * big_u[:, None, None, None], eps)
    for axis in range(3):
        np.testing.assert_allclose(got[axis], -0.1 * mu * k**2 * s * big_u[axis],
                                   atol=1e-12 * mu * k**2 * 0.02)


def test_cell_kernel_puts_a_sphere_in_the_cell_that_holds_it():
    """kernel "cell": one sphere off the cell centres deposits its whole volume in the cell
    that holds its centre (phi = (pi/6)/h^3 there, 0 elsewhere), and the drag it feels at rest
    in a gas moving in that cell alone is that cell's: in the direction of the cell's gas
    velocity. The trilinear kernel spreads the same sphere over 8 cells."""
    box, h = 12.0, 2.0
    for kernel, cells in (("cell", 1), ("trilinear", 8)):
        gas, x = _one_particle_phi(h, kernel, box=box)
        held = tuple(int(c) for c in np.floor(x / h))
        assert np.count_nonzero(gas.phi) == cells
        if kernel == "cell":
            assert gas.phi[held] == pytest.approx((np.pi / 6.0) / h**3, rel=1e-12)
            gas.j[...] = 0.0
            gas.j[(0, *held)] = 0.01  # gas moving along x in the sphere's cell only
            force = np.empty((1, 3))
            gas.couple(x[None], np.zeros((1, 3)), force)
            assert force[0, 0] > 0.0 and np.allclose(force[0, 1:], 0.0, atol=1e-15)


def test_gaussian_kernel_refuses_the_thermal_drag():
    with pytest.raises(ValueError, match="thermal_drag"):
        PeriodicGas(6.0, 6, 1e-3, 2e-4, 0.02, kernel="gaussian", thermal_drag="wylie")
    with pytest.raises(ValueError, match="kernel = 'cubic'"):
        PeriodicGas(6.0, 6, 1e-3, 2e-4, 0.02, kernel="cubic")
    with pytest.raises(ValueError, match="viscous_stress = 'full'"):
        PeriodicGas(6.0, 6, 1e-3, 2e-4, 0.02, viscous_stress="full")
