"""The partially saturated method (:mod:`hcsflow.backends.dns.psm`): the sweep where no sphere
reaches equals the fluid kernel bit for bit, the solid fraction holds a sphere's volume, plane
Poiseuille flow between PSM walls and the drag of a simple cubic array, fixed and settling,
against closed forms and Zick & Homsy (1982), momentum conserved, checkpoints resumed bit for
bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hcsflow.backends.dns import kernels_cpu, lattice, layout, psm
from hcsflow.backends.dns.coupled_sweep import sphere_sums
from hcsflow.backends.dns.solver import Simulation
from hcsflow.backends.dns.validate import drag_validation, momentum_check, settling_validation


def _random_populations(shape, dtype, seed=3):
    rng = np.random.default_rng(seed)
    f = kernels_cpu.padded_like(np.empty((19, *shape), dtype=dtype))
    f[...] = (lattice.WEIGHTS[:, None, None, None]
              * (1.0 + 0.05 * rng.standard_normal((19, *shape)))).astype(dtype)
    return f


@pytest.mark.parametrize("dtype", ["float64", "float32"])
@pytest.mark.parametrize("force", [None, (2e-6, -1e-6, 5e-7)], ids=["unforced", "forced"])
@pytest.mark.parametrize("pushed", [True, False], ids=["pushed", "local"])
def test_uncovered_nodes_are_the_fluid_kernel_bit_for_bit(pushed, force, dtype):
    # One sphere in a corner of the box: the rows it does not reach take the plain kernel, the
    # rows it does are split around it; every node it does not cover must come out as the
    # fluid kernel's, bit for bit (the solid collision at B = 0 adds exact zeros).
    shape = (12, 10, 14)
    f = _random_populations(shape, dtype)
    g = kernels_cpu.padded_like(f)
    g[...] = f
    b = np.zeros(shape)
    owner = np.empty(shape, np.int32)
    pos = np.array([[2.3, 2.6, 3.1]])
    psm.solid_fraction(pos, 1.7, 1.0, b, owner)
    assert 0 < np.count_nonzero(b) < b.size // 10
    zeros = np.zeros((1, 3))
    psm.psm_stream_collide(f, 0.9, 1.2, pushed, b, owner, pos, zeros, zeros, 1.7,
                           sphere_sums(1, 1.7), force)
    kernels_cpu.stream_collide(g, 0.9, 1.2, pushed, solid=None if force is None else
                               np.zeros(shape, np.uint8), force=force)
    fa = layout.canonical(np.asarray(f), not pushed)
    ga = layout.canonical(np.asarray(g), not pushed)
    free = owner < 0
    assert np.array_equal(fa[:, free], ga[:, free])
    assert not np.array_equal(fa[:, ~free], ga[:, ~free])


def test_solid_fraction_holds_the_sphere_volume():
    # The linear estimate eps = clip(a + 1/2 - r, 0, 1) summed over the nodes against
    # 4 pi a^3/3; measured +0.99% at a = 5 (10 nodes per d), off the lattice's symmetry points.
    shape = (16, 16, 16)
    b = np.empty(shape)
    eps = np.empty(shape)
    owner = np.empty(shape, np.int32)
    psm.solid_fraction(np.array([[7.75, 8.1, 7.6]]), 5.0, 1.0, b, owner, eps)
    assert eps.sum() / (4.0 / 3.0 * math.pi * 125.0) == pytest.approx(1.0, abs=0.015)
    assert np.array_equal(b, eps)  # the default weighting, B = eps
    assert set(np.unique(owner)) == {-1, 0}
    psm.solid_fraction(np.array([[7.75, 8.1, 7.6]]), 5.0, 1.0, b, owner, eps,
                       weighting="noble_torczynski")
    assert np.allclose(b, psm.b_weight(eps, 1.0))
    with pytest.raises(ValueError, match="weighting = 'x' must be one of"):
        psm.solid_fraction(np.zeros((1, 3)), 1.0, 1.0, b, owner, weighting="x")


def test_plane_poiseuille_between_psm_walls():
    # Plane Poiseuille flow (closed form u = g y (W - y)/(2 nu)) driven by a body force between
    # two slabs of fully covered nodes (B = 1, a wall at rest): in the fluid the profile is the
    # parabola's to round-off (second difference -g/nu), and the walls sit within 0.1 node of
    # half-way between the last covered and the first fluid node (measured: centre velocity
    # 1.5% above the half-way parabola, a slip of 0.065 node).
    nx, ny, nz = 4, 20, 4
    nu = 1.0 / 6.0
    lam_e, lam_o = lattice.relaxation_rates(nu)
    f = kernels_cpu.padded_like(np.empty((19, nx, ny, nz)))
    kernels_cpu.fill_equilibrium(f, 1.0, 0.0, 0.0, 0.0)
    b = np.zeros((nx, ny, nz))
    owner = np.full((nx, ny, nz), -1, np.int32)
    b[:, 0:3, :] = 1.0
    owner[:, 0:3, :] = 0
    pos = np.array([[1.5, 1.0, 1.5]])
    zeros = np.zeros((1, 3))
    acc = sphere_sums(1, 1.0)
    g = 1e-6
    pushed = True
    for _ in range(8000):
        force, _ = psm.psm_stream_collide(f, lam_e, lam_o, pushed, b, owner, pos, zeros, zeros,
                                          1.0, acc, (g, 0.0, 0.0))
        pushed = not pushed
    fc = layout.canonical(np.asarray(f), pushed)
    jx = np.tensordot(lattice.VELOCITIES[:, 0].astype(float), fc, 1)
    u = ((jx - 0.5 * g * (1.0 - b)) / fc.sum(axis=0))[1, :, 2]
    assert force[0, 0] == pytest.approx(g * (1.0 - b).sum(), rel=1e-6)  # steady: balanced
    curvature = u[5:18] - 2.0 * u[4:17] + u[3:16]
    assert np.allclose(curvature, -g / nu, rtol=1e-4)
    width = 17.0
    u_centre = g * width**2 / (8.0 * nu)
    # the wall's place from the centre velocity: u_c = g W_eff^2/(8 nu)
    w_eff = math.sqrt(8.0 * nu * u.max() / g)
    assert abs(w_eff - width) / 2.0 < 0.1
    assert u.max() == pytest.approx(u_centre, rel=0.03)


@pytest.mark.parametrize(("phi", "nu"), [(0.125, 1.0 / 6.0), (0.125, 0.06), (0.216, 0.06)],
                         ids=["phi0.125-tau1", "phi0.125-tau0.68", "phi0.216-tau0.68"])
def test_psm_drag_sc_array_zick_homsy(phi, nu):
    # 10 nodes per diameter, the hydrodynamic radius of the input radius d/2 calibrated in the
    # dilute cell at the same tau (radius.psm_input_radius: 1.0067 d/2 at tau 1, 1.0388 d/2 at
    # tau 0.68, the HCS runs' tau at Re_T0 5): measured -1.1% (tau 1, phi_h 0.130), -0.6% (tau
    # 0.68, phi_h 0.143) and -3.8% (tau 0.68, phi_h 0.267, gaps of 3 nodes) from Zick & Homsy
    # (1982, Table 2); at tau 1, phi_h 0.243 -5.0% (not asserted: on the tolerance). 5% is the
    # bounce-back check's tolerance. Taking d/2 as hydrodynamic instead reads +1.2% at tau 1
    # and +14% at 0.68: the calibration at the run's tau is needed (docs/dns.md).
    out = drag_validation(phi, 10, nu=nu, boundary="psm")
    assert out["boundary"] == "psm"
    assert abs(out["force_balance_rel"]) < 1e-4
    assert out["converged"]
    assert abs(out["rel_error"]) < 0.05, out


def test_psm_settling_sphere_matches_fixed_array_and_zick_homsy():
    # A free sphere settling through the SC cell (density ratio 4, Re 0.06, 6 nodes travelled),
    # the body force on the fluid share sum(1 - B): measured K 4.416, +1.1% from Zick & Homsy
    # and -0.07% from the fixed sphere in the same cell, the halves of the window 0.2% apart
    # (bounce-back: -1.5% and -1.3%). Tolerances those of the bounce-back check: 5% and 3%.
    out = settling_validation(0.125, 10, boundary="psm")
    assert out["boundary"] == "psm"
    assert abs(out["rel_error"]) < 0.05, out
    assert abs(out["rel_to_fixed"]) < 0.03, out
    assert out["nodes_travelled"] > 5.0


def test_psm_momentum_is_conserved():
    out = momentum_check(200, boundary="psm")
    assert out["abs_error"] < 1e-12 * out["scale"], out


def test_psm_checkpoint_resumes_bit_for_bit():
    rng = np.random.default_rng(5)
    pos = np.array([[4.2, 5.1, 6.3], [12.5, 11.2, 10.8]])
    kwargs = dict(radius=3.0, nu=0.05, mass=2000.0, inertia=7200.0, restitution=0.9,
                  lub_cutoff=0.5, boundary="psm")
    a = Simulation((18, 18, 18), pos, 0.02 * rng.standard_normal((2, 3)), **kwargs)
    a.run(7)
    b = Simulation((18, 18, 18), pos, np.zeros((2, 3)), **kwargs)
    b.load_state(a.state())
    a.run(5)
    b.run(5)
    assert np.array_equal(a.populations(), b.populations())
    assert np.array_equal(a.positions, b.positions)
    assert np.array_equal(a.velocities, b.velocities)


def test_psm_bad_input_names_the_key():
    with pytest.raises(ValueError, match="boundary = 'walls' must be one of"):
        Simulation((8, 8, 8), np.zeros((0, 3)), np.zeros((0, 3)), radius=1.0, nu=0.1,
                   boundary="walls")
    with pytest.raises(ValueError, match="CPU only"):
        Simulation((8, 8, 8), np.zeros((0, 3)), np.zeros((0, 3)), radius=1.0, nu=0.1,
                   boundary="psm", device="cuda")
