"""DNS walls and particles: half-way bounce-back (``bounce_back``), the solid map and covering
(``solid_map``, ``covering``) of a moving sphere, and the contacts (``contacts``: event-driven
collisions and the lubrication correction)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hcsflow.backends.dns import bounce_back, contacts, kernels_cpu, layout, solid_map
from hcsflow.backends.dns.lattice import VELOCITIES, relaxation_rates
from hcsflow.backends.dns.solver import Simulation


def test_poiseuille_exact_with_magic_parameter():
    # TRT with Lambda = 3/16 and half-way bounce-back gives the exact parabola (walls half-way
    # between nodes); the run is 15 viscous times long, so the remaining transient is < 1e-9.
    nx = ny = 3
    nz = 12
    solid = np.zeros((nx, ny, nz), np.uint8)
    solid[:, :, 0] = 1
    solid[:, :, -1] = 1
    links = [(x, y, z, q) for x in range(nx) for y in range(ny) for z in range(1, nz - 1)
             for q in range(1, 19)
             if solid[(x + VELOCITIES[q, 0]) % nx, (y + VELOCITIES[q, 1]) % ny,
                      z + VELOCITIES[q, 2]]]
    links = np.array(links)
    nodes, dirs = links[:, :3].astype(np.int32), links[:, 3].astype(np.int32)
    u_b = np.zeros((len(links), 3))
    link_force = np.zeros((len(links), 3))
    nu, gx = 1.0 / 6.0, 1e-6
    lam_e, lam_o = relaxation_rates(nu)
    f = kernels_cpu.padded_like(np.empty((19, nx, ny, nz)))
    kernels_cpu.fill_equilibrium(f, 1.0, 0.0, 0.0, 0.0)
    pushed = True
    for _ in range(int(15 * (nz - 2) ** 2 / nu)):
        bounce_back.apply_links(f, nodes, dirs, u_b, 0.0, pushed, link_force)
        kernels_cpu.stream_collide(f, lam_e, lam_o, pushed, solid=solid, force=(gx, 0.0, 0.0))
        pushed = not pushed
    z = np.arange(1, nz - 1)
    f = layout.canonical(f, pushed)
    u = np.einsum("qxyz,q->z", f, VELOCITIES[:, 0])[1:-1] / (nx * ny) - 0.5 * gx
    exact = gx / (2 * nu) * (z - 0.5) * (nz - 1.5 - z)
    assert np.abs(u / exact - 1).max() < 1e-8
    # the walls take exactly the momentum the force puts in
    assert link_force[:, 0].sum() == pytest.approx(gx * nx * ny * (nz - 2), rel=1e-8)


def test_elastic_collisions_conserve_energy_and_momentum():
    rng = np.random.default_rng(3)
    box = np.array([40.0, 40.0, 40.0])
    pos = np.array([[x, y, z] for x in (5.0, 15.0, 25.0, 35.0) for y in (5.0, 15.0, 25.0)
                    for z in (5.0, 20.0)]) + 0.3 * rng.standard_normal((24, 3))
    vel = rng.standard_normal((24, 3))
    e0 = (vel**2).sum()
    p0 = vel.sum(0)
    n_coll = 0
    for _ in range(200):
        n_coll += contacts.advance_collisions(pos, vel, 0.5, 8.0, 1.0, box)
    assert n_coll > 20
    # round-off: each collision changes |v|^2 by ~1e-16 relative
    assert (vel**2).sum() == pytest.approx(e0, rel=1e-12)
    assert np.abs(vel.sum(0) - p0).max() < 1e-12
    assert contacts.check_no_overlap(pos, 8.0, box, tol=1e-9) >= 1 - 1e-9


def test_head_on_inelastic_collision():
    box = np.array([50.0, 50.0, 50.0])
    pos = np.array([[10.0, 10.0, 10.0], [20.0, 10.0, 10.0]])
    vel = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    n = contacts.advance_collisions(pos, vel, 5.0, 8.0, 0.9, box)
    assert n == 1
    # contact at t = 1 (gap 2, closing speed 2); afterwards speeds e = 0.9 for the rest, 4
    np.testing.assert_allclose(vel, [[-0.9, 0, 0], [0.9, 0, 0]], atol=1e-15)
    np.testing.assert_allclose(pos[:, 0], [11.0 - 3.6, 19.0 + 3.6], atol=1e-12)


def test_lubrication_pair_force():
    """The squeeze-film force between two equal spheres approaching along their line of
    centres, against Jeffrey & Onishi (1984, J. Fluid Mech. 139, 261; Kim & Karrila 1991,
    sec. 9.3): ``F_1 = -6 pi mu a (X11 U_1 + X12 U_2)`` with ``X11 = -X12 = 1/(4 xi) + O(ln xi)``,
    ``xi = h/a``, i.e. ``|F| = 6 pi mu a V a/(4h)`` for a closing speed ``V``. The code adds the
    singular part beyond what the lattice resolves (cut-off ``h_c``), so the coefficient of
    ``1/h`` between two gaps is the printed 1/4; the pair forces are equal and opposite and
    along the line of centres; nothing acts beyond ``h_c``."""
    box = np.array([100.0, 100.0, 100.0])
    a, mu, h_c, eps = 4.0, 0.05, 0.5, 0.01
    closing = 0.02
    vel = np.array([[0.5 * closing, 0.0, 0.0], [-0.5 * closing, 0.0, 0.0]])

    def force(gap):
        pos = np.array([[10.0, 10.0, 10.0], [10.0 + 2 * a + gap, 10.0, 10.0]])
        return contacts.lubrication_forces(pos, vel, a, mu, h_c, eps, box)

    f1, f2 = force(0.05), force(0.2)
    coefficient = (f1[0, 0] - f2[0, 0]) / (1 / 0.05 - 1 / 0.2) / (6 * math.pi * mu * a * a
                                                                 * closing)
    assert -coefficient == pytest.approx(0.25, rel=1e-12)  # repulsive: sphere 0 pushed to -x
    np.testing.assert_allclose(f1[1], -f1[0], rtol=0, atol=1e-18)
    assert np.abs(f1[:, 1:]).max() == 0.0
    assert np.abs(force(0.6)).max() == 0.0
    # below eps the gap is held at eps: the force stays finite
    assert force(0.001)[0, 0] == pytest.approx(force(eps)[0, 0], rel=1e-12)


def test_refill_and_covering_follow_the_sphere():
    mass = 5.0 * 4.0 / 3.0 * math.pi * 27.0  # density 5
    sim = Simulation((16, 16, 16), [[7.3, 8.1, 7.9]], [[0.05, 0.0, 0.0]], radius=3.0, nu=0.1,
                     mass=mass, inertia=0.4 * mass * 9.0)
    n_solid = int(sim.solid_host.sum())
    sim.run(40)  # moves ~2 nodes
    assert 7.3 + 1.0 < sim.positions[0, 0] < 7.3 + 40 * 0.05  # slowed by the drag
    owner = np.empty_like(sim.owner)
    solid_map.mark_owner(owner, sim.positions, 3.0)
    np.testing.assert_array_equal(owner, sim.owner)
    assert abs(int(sim.solid_host.sum()) - n_solid) < 0.15 * n_solid
    f = sim.populations()
    fluid = sim.solid_host == 0
    assert np.isfinite(f[:, fluid]).all()
    assert f[:, fluid].sum(0).min() > 0.9


def _all_pairs_collisions(pos, vel, dt, sigma, restitution, box):
    """The event-driven step with every pair searched at every event (the specification of
    :func:`contacts.advance_collisions`, which searches only the pairs that can touch)."""
    remaining, events, n = dt, 0, pos.shape[0]
    while True:
        t_min, pi, pj = math.inf, -1, -1
        for i in range(n):
            for j in range(i + 1, n):
                t = contacts.pair_contact_time(pos, vel, i, j, sigma * sigma, *box)
                if t < t_min:
                    t_min, pi, pj = t, i, j
        if t_min > remaining:
            t_min, pi = remaining, -1
        pos += vel * t_min
        remaining -= t_min
        if pi < 0:
            break
        contacts.collide_pair(pos, vel, pi, pj, restitution, *box)
        events += 1
    pos -= box * np.floor(pos / box)
    return events


def _crowded(n, box_side, sigma, seed):
    """``n`` non-overlapping spheres of diameter ``sigma`` at random in a cubic box."""
    rng = np.random.default_rng(seed)
    box = np.full(3, float(box_side))
    pos = np.empty((0, 3))
    while pos.shape[0] < n:
        x = rng.random(3) * box
        r = pos - x
        r -= box * np.round(r / box)
        if not pos.shape[0] or (r * r).sum(1).min() > (1.05 * sigma) ** 2:
            pos = np.vstack([pos, x])
    return pos, rng.standard_normal((n, 3)), box


@pytest.mark.parametrize("n, box_side, dt", [(120, 40.0, 3.0), (12, 14.0, 1.0), (30, 60.0, 8.0)],
                         ids=["cells", "few-cells", "dilute"])
def test_collisions_over_near_pairs_equal_an_all_pairs_search_bit_for_bit(n, box_side, dt):
    # Many events per step (dt several collision times), inelastic so that speeds change;
    # "few-cells" has fewer than three cells per axis (the all-pairs branch of near_pairs).
    pos, vel, box = _crowded(n, box_side, 4.0, 5)
    ref_pos, ref_vel = pos.copy(), vel.copy()
    events = ref_events = 0
    for _ in range(6):
        events += contacts.advance_collisions(pos, vel, dt, 4.0, 0.8, box)
        ref_events += _all_pairs_collisions(ref_pos, ref_vel, dt, 4.0, 0.8, box)
    assert ref_events >= 8 and events == ref_events
    assert np.array_equal(pos, ref_pos) and np.array_equal(vel, ref_vel)


@pytest.mark.parametrize("box_side", [30.0, 9.0], ids=["cells", "few-cells"])
def test_near_pairs_are_every_pair_within_the_cutoff_in_order(box_side):
    pos, _, box = _crowded(80, box_side, 1.0, 7)
    pos[:5] += box  # outside the box: periodic images
    pos[5:10] -= 0.5 * box
    cutoff = 4.0
    expected = [(i, j) for i in range(80) for j in range(i + 1, 80)
                if contacts._distance2(pos, i, j, box) < cutoff**2]
    got = contacts.near_pairs(pos, cutoff, box)
    assert got.dtype == np.int64 and len(expected) > 20
    assert [tuple(p) for p in got] == expected


def test_lubrication_over_near_pairs_equals_the_all_pairs_sum_bit_for_bit():
    pos, vel, box = _crowded(150, 30.0, 4.0, 9)
    radius, mu, h_cut, eps = 2.0, 0.1, 1.5, 0.05
    got = contacts.lubrication_forces(pos, vel, radius, mu, h_cut, eps, box)
    ref = np.zeros_like(got)
    for i in range(150):
        for j in range(i + 1, 150):
            f = np.array(contacts.lubrication_pair(pos, vel, i, j, radius, mu, h_cut, eps, *box))
            ref[i] += f
            ref[j] -= f
    assert np.abs(ref).max() > 0
    assert np.array_equal(got, ref)


@pytest.mark.parametrize("pushed", [True, False], ids=["pushed", "local"])
def test_sphere_forces_equal_the_link_forces_summed_in_list_order(pushed):
    # The per-sphere parallel bounce-back gives each sphere the sum of its links' forces and
    # torques taken one after the other in list order (bit for bit), with the wall velocity
    # V + Omega x r_b at each link's midpoint r_b = x + c_q/2 - X, and writes the same ghost
    # places as the per-link bounce-back given those wall velocities.
    rng = np.random.default_rng(4)
    pos = np.array([[5.2, 5.1, 6.3], [13.4, 12.2, 5.7], [6.1, 14.0, 13.3]])
    sim = Simulation((20, 20, 20), pos, 0.01 * rng.standard_normal((3, 3)), radius=3.1,
                     nu=0.1, mass=600.0, inertia=2300.0,
                     omegas=0.002 * rng.standard_normal((3, 3)))
    sim.run(3)
    links = bounce_back.build_links(sim.owner, sim.positions, sim.radius)
    nodes, dirs, starts = links
    part = np.repeat(np.arange(3), np.diff(starts))  # the sphere of each link
    r_b = np.array([[solid_map._wrap(float(nodes[s, a]) + 0.5 * VELOCITIES[dirs[s], a]
                                     - sim.positions[part[s], a], 20) for a in range(3)]
                    for s in range(len(dirs))])
    v, w = sim.velocities[part], sim.omegas[part]  # V + Omega x r_b, added left to right
    u_b = np.stack([v[:, 0] + w[:, 1] * r_b[:, 2] - w[:, 2] * r_b[:, 1],
                    v[:, 1] + w[:, 2] * r_b[:, 0] - w[:, 0] * r_b[:, 2],
                    v[:, 2] + w[:, 0] * r_b[:, 1] - w[:, 1] * r_b[:, 0]], axis=1)
    f_links, f_spheres = sim.ops.to_device(sim.f), sim.ops.to_device(sim.f)
    link_force = np.zeros((len(dirs), 3))
    bounce_back.apply_links(f_links, nodes, dirs, u_b, 1.0, pushed, link_force)
    force, torque = bounce_back.sphere_forces(f_spheres, links, sim.positions, sim.velocities,
                                              sim.omegas, 1.0, pushed)
    assert np.array_equal(np.asarray(f_links), np.asarray(f_spheres))
    ref_f, ref_t = np.zeros((3, 3)), np.zeros((3, 3))
    for s in range(len(dirs)):
        ref_f[part[s]] += link_force[s]
        ref_t[part[s]] += np.cross(r_b[s], link_force[s])
    assert np.abs(ref_f).max() > 0 and np.abs(ref_t).max() > 0
    assert np.array_equal(force, ref_f) and np.array_equal(torque, ref_t)
