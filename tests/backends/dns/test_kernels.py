"""DNS lattice and kernels (``lattice``, ``kernels_cpu``): the in-place CPU kernels against a
plain numpy step in both layouts, and the lattice viscosity of a decaying shear wave."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hcsflow.backends.dns import kernels_cpu, layout
from hcsflow.backends.dns.lattice import (
    OPPOSITE,
    VELOCITIES,
    WEIGHTS,
    relaxation_rates,
)


def _reference_step(f: np.ndarray, lam_e: float, lam_o: float, g) -> np.ndarray:
    """Plain numpy pull-stream + TRT + Guo forcing (the kernels' specification)."""
    g = np.asarray(g, dtype=float)
    fs = np.empty_like(f, dtype=float)
    for q in range(19):
        fs[q] = np.roll(f[q], shift=tuple(VELOCITIES[q]), axis=(0, 1, 2))
    rho = fs.sum(0)
    u = (np.einsum("qxyz,qa->axyz", fs, VELOCITIES) + 0.5 * g[:, None, None, None]) / rho
    cu = np.einsum("qa,axyz->qxyz", VELOCITIES, u)
    feq = WEIGHTS[:, None, None, None] * rho * (1 + 3 * cu + 4.5 * cu**2 - 1.5 * (u * u).sum(0))
    cg = (VELOCITIES @ g)[:, None, None, None]
    src = WEIGHTS[:, None, None, None] * (3 * (cg - np.einsum("a,axyz->xyz", g, u)) + 9 * cu * cg)

    def even(a):
        return 0.5 * (a + a[OPPOSITE])

    def odd(a):
        return 0.5 * (a - a[OPPOSITE])

    return (fs - lam_e * (even(fs) - even(feq)) - lam_o * (odd(fs) - odd(feq))
            + (1 - lam_e / 2) * even(src) + (1 - lam_o / 2) * odd(src))


def _padded(f: np.ndarray) -> np.ndarray:
    out = kernels_cpu.padded_like(f)
    out[...] = f
    return out


def _random_populations(shape, dtype, seed):
    rng = np.random.default_rng(seed)
    f = WEIGHTS[:, None, None, None] * (1 + 0.05 * rng.standard_normal((19, *shape)))
    return f.astype(dtype)


# z lengths: fewer nodes than one vector (4 in float64, 8 in float32), a whole number of
# vectors, a remainder, and rows of one node.
SHAPES = [(5, 6, 7), (4, 3, 10), (3, 4, 13), (2, 2, 3), (2, 3, 16), (3, 2, 1)]


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: "x".join(map(str, s)))
@pytest.mark.parametrize("dtype, tol", [("float64", 1e-15), ("float32", 3e-7)])
@pytest.mark.parametrize("force", [None, (1e-3, -2e-3, 5e-4)], ids=["plain", "forced"])
def test_cpu_kernels_match_reference_in_both_layouts(dtype, tol, shape, force):
    # Two in-place steps, one from each layout, each against the numpy pull-stream step on the
    # canonical populations. float64: the same arithmetic in another order (round-off).
    # float32: the moments are summed in float32 (19 terms, ulp(0.34) = 3e-8), so a few tens
    # of ulps at most.
    f = _random_populations(shape, dtype, 1)
    lam_e, lam_o = relaxation_rates(0.1)
    g = (0.0, 0.0, 0.0) if force is None else force
    arr = _padded(layout.from_canonical(f))
    before = f
    for pushed in (True, False):
        kernels_cpu.stream_collide(arr, lam_e, lam_o, pushed, force=force)
        after = layout.canonical(arr, not pushed)
        assert np.abs(after - _reference_step(before, lam_e, lam_o, g)).max() < tol
        assert np.abs(after - before).max() > 1e-4  # the step did something
        before = after


def _places_of(nodes: np.ndarray, pushed: bool) -> np.ndarray:
    """Mask of the places ``(slot, x, y, z)`` that a step from the layout ``pushed`` reads and
    writes for the nodes marked in ``nodes``: their own 19 slots from the pushed layout, slot
    ``q`` of ``x + c_q`` from the local one (:mod:`hcsflow.backends.dns.layout`)."""
    places = np.zeros((19, *nodes.shape), bool)
    for q in range(19):
        places[q] = (np.roll(nodes, tuple(VELOCITIES[q]), axis=(0, 1, 2)) if not pushed
                     else nodes) != 0
    return places


@pytest.mark.parametrize("dtype", ["float64", "float32"])
@pytest.mark.parametrize("pushed", [True, False], ids=["from_pushed", "from_local"])
def test_masked_kernel_skips_solid_nodes_and_equals_the_plain_one_on_fluid(dtype, pushed):
    # Fluid nodes get the reference step (pulling the ghosts of solid nodes as they stand);
    # the places a step would touch for the solid nodes keep their values; with no solid node
    # the masked kernel gives the plain kernel's values bit for bit.
    rng = np.random.default_rng(2)
    shape = (6, 5, 16)
    f = _random_populations(shape, dtype, 2)
    solid = (rng.random(shape) < 0.3).astype(np.uint8)
    lam_e, lam_o = relaxation_rates(0.05)
    start = layout.from_canonical(f) if pushed else np.ascontiguousarray(f[OPPOSITE])
    arr = _padded(start)
    kernels_cpu.stream_collide(arr, lam_e, lam_o, pushed, solid=solid)
    ref = _reference_step(f, lam_e, lam_o, (0, 0, 0))
    fluid = solid == 0
    tol = 1e-15 if dtype == "float64" else 3e-7
    got = layout.canonical(arr, not pushed)
    assert np.abs(got[:, fluid] - ref[:, fluid]).max() < tol
    kept = _places_of(solid, pushed)
    assert kept.sum() == 19 * solid.sum()
    assert np.array_equal(np.asarray(arr)[kept], start[kept])
    plain, masked = _padded(start), _padded(start)
    kernels_cpu.stream_collide(plain, lam_e, lam_o, pushed)
    kernels_cpu.stream_collide(masked, lam_e, lam_o, pushed, solid=np.zeros(shape, np.uint8))
    assert np.array_equal(masked, plain)


def test_padded_layout_has_row_halos_and_spreads_rows_over_cache_sets():
    f = np.empty((19, 64, 64, 64))
    p = kernels_cpu.padded_like(f)
    assert p.shape == f.shape and p.dtype == f.dtype
    rows = kernels_cpu._rows(p)
    assert rows.shape == (19, 64, 64, 66) and rows[3, 7].flags.c_contiguous
    assert np.shares_memory(rows[..., 1:65], p) and np.array_equal(rows[..., 1:65], p)
    assert p.strides[1] % 4096 != 0 and p.strides[0] % 4096 != 0


def test_kernel_refuses_unpadded_arrays_and_a_solid_map_of_another_shape():
    f = kernels_cpu.padded_like(np.empty((19, 4, 4, 8)))
    lam_e, lam_o = relaxation_rates(0.1)
    with pytest.raises(ValueError, match="padded_like"):
        kernels_cpu.stream_collide(np.ones((19, 4, 4, 8)), lam_e, lam_o, True)
    with pytest.raises(ValueError, match="padded_like"):
        kernels_cpu.stream_collide(f[..., ::2], lam_e, lam_o, False)
    with pytest.raises(ValueError, match="19, nx, ny, nz"):
        kernels_cpu.stream_collide(f[:18], lam_e, lam_o, True)
    with pytest.raises(ValueError, match="solid"):
        kernels_cpu.stream_collide(f, lam_e, lam_o, True, solid=np.zeros((4, 4, 7), np.uint8))


def test_shear_wave_decays_at_lattice_viscosity():
    # u_x = U sin(k y) decays as exp(-nu k^2 t); with k = 2 pi/32 the lattice's O(k^2) error is
    # ~0.2%, so 0.5% tolerance.
    n, nu, amp = 32, 1.0 / 6.0, 1e-4
    lam_e, lam_o = relaxation_rates(nu)
    k = 2 * math.pi / n
    y = np.arange(n)
    ux = amp * np.sin(k * y)
    start = np.empty((19, 4, n, 4))
    for q in range(19):
        cu = VELOCITIES[q, 0] * ux
        start[q] = (WEIGHTS[q] * (1 + 3 * cu + 4.5 * cu**2 - 1.5 * ux**2))[None, :, None]
    f = _padded(layout.from_canonical(start))
    amplitudes = []
    pushed = True
    for t in range(400):
        kernels_cpu.stream_collide(f, lam_e, lam_o, pushed)
        pushed = not pushed
        if t in (99, 399):
            j = np.einsum("qxyz,q->y", layout.canonical(f, pushed), VELOCITIES[:, 0]) / 16
            amplitudes.append((j * np.sin(k * y)).sum() * 2 / n)
    nu_measured = math.log(amplitudes[0] / amplitudes[1]) / (300 * k * k)
    assert nu_measured == pytest.approx(nu, rel=5e-3)
