"""DNS lattice and kernels (``lattice``, ``kernels_cpu``): the CPU kernels against a plain numpy
step, and the lattice viscosity of a decaying shear wave."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hcsflow.backends.dns import kernels_cpu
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


# z lengths: fewer nodes than one vector chunk (4 in float64, 8 in float32), a whole number of
# chunks, a remainder (the overlapping last chunk), and rows of one node.
SHAPES = [(5, 6, 7), (4, 3, 10), (3, 4, 13), (2, 2, 3), (2, 3, 16), (3, 2, 1)]


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: "x".join(map(str, s)))
@pytest.mark.parametrize("dtype, tol", [("float64", 1e-15), ("float32", 3e-7)])
def test_cpu_kernels_match_reference(dtype, tol, shape):
    # float64: the same arithmetic in another order (round-off). float32: the moments are summed
    # in float32 (19 terms, ulp(0.34) = 3e-8), so a few tens of ulps at most.
    rng = np.random.default_rng(1)
    f = (WEIGHTS[:, None, None, None] * (1 + 0.05 * rng.standard_normal((19, *shape))))
    f = f.astype(dtype)
    lam_e, lam_o = relaxation_rates(0.1)
    g = (1e-3, -2e-3, 5e-4)
    src = _padded(f)
    out = kernels_cpu.padded_like(f)
    kernels_cpu.stream_collide_forced(src, out, lam_e, lam_o, *g, np.zeros(shape, np.uint8))
    assert np.abs(out - _reference_step(f, lam_e, lam_o, g)).max() < tol
    kernels_cpu.stream_collide(src, out, lam_e, lam_o)
    assert np.abs(out - _reference_step(f, lam_e, lam_o, (0, 0, 0))).max() < tol
    # The kernels write the halos of f_src, never its nodes.
    assert np.array_equal(src, f)


@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_masked_kernel_skips_solid_nodes_and_equals_the_plain_one_on_fluid(dtype):
    # Fluid nodes get the reference step; solid nodes keep what f_dst held; with no solid node
    # the masked kernel gives the plain kernel's values bit for bit.
    rng = np.random.default_rng(2)
    shape = (6, 5, 16)
    f = (WEIGHTS[:, None, None, None] * (1 + 0.05 * rng.standard_normal((19, *shape))))
    f = f.astype(dtype)
    solid = (rng.random(shape) < 0.3).astype(np.uint8)
    lam_e, lam_o = relaxation_rates(0.05)
    src = _padded(f)
    out = kernels_cpu.padded_like(f)
    out[...] = -1.0
    kernels_cpu.stream_collide_masked(src, out, lam_e, lam_o, solid)
    ref = _reference_step(f, lam_e, lam_o, (0, 0, 0))
    fluid = solid == 0
    tol = 1e-15 if dtype == "float64" else 3e-7
    assert np.abs(out[:, fluid] - ref[:, fluid]).max() < tol
    assert np.all(out[:, ~fluid] == -1.0)
    plain = kernels_cpu.padded_like(f)
    kernels_cpu.stream_collide(src, plain, lam_e, lam_o)
    kernels_cpu.stream_collide_masked(src, out, lam_e, lam_o, np.zeros(shape, np.uint8))
    assert np.array_equal(out, plain)


def test_padded_layout_has_row_halos_and_spreads_rows_over_cache_sets():
    f = np.empty((19, 64, 64, 64))
    p = kernels_cpu.padded_like(f)
    assert p.shape == f.shape and p.dtype == f.dtype
    rows = kernels_cpu._rows(p)
    assert rows.shape == (19, 64, 64, 66) and rows[3, 7].flags.c_contiguous
    assert np.shares_memory(rows[..., 1:65], p) and np.array_equal(rows[..., 1:65], p)
    assert p.strides[1] % 4096 != 0 and p.strides[0] % 4096 != 0


def test_kernel_refuses_overlapping_unpadded_or_mismatched_arrays():
    f = kernels_cpu.padded_like(np.empty((19, 4, 4, 8)))
    lam_e, lam_o = relaxation_rates(0.1)
    with pytest.raises(ValueError, match="distinct"):
        kernels_cpu.stream_collide(f, f, lam_e, lam_o)
    with pytest.raises(ValueError, match="padded_like"):
        kernels_cpu.stream_collide(f, np.ones((19, 4, 4, 8)), lam_e, lam_o)
    with pytest.raises(ValueError, match="padded_like"):
        kernels_cpu.stream_collide(f[..., ::2], kernels_cpu.padded_like(f[..., ::2]), lam_e,
                                   lam_o)
    with pytest.raises(ValueError, match="one dtype"):
        kernels_cpu.stream_collide(f, np.ones((19, 4, 4, 8), np.float32), lam_e, lam_o)


def test_shear_wave_decays_at_lattice_viscosity():
    # u_x = U sin(k y) decays as exp(-nu k^2 t); with k = 2 pi/32 the lattice's O(k^2) error is
    # ~0.2%, so 0.5% tolerance.
    n, nu, amp = 32, 1.0 / 6.0, 1e-4
    lam_e, lam_o = relaxation_rates(nu)
    k = 2 * math.pi / n
    y = np.arange(n)
    ux = amp * np.sin(k * y)
    f = kernels_cpu.padded_like(np.empty((19, 4, n, 4)))
    for q in range(19):
        cu = VELOCITIES[q, 0] * ux
        f[q] = (WEIGHTS[q] * (1 + 3 * cu + 4.5 * cu**2 - 1.5 * ux**2))[None, :, None]
    tmp = kernels_cpu.padded_like(f)
    amplitudes = []
    for t in range(400):
        kernels_cpu.stream_collide(f, tmp, lam_e, lam_o)
        f, tmp = tmp, f
        if t in (99, 399):
            j = np.einsum("qxyz,q->y", f, VELOCITIES[:, 0]) / 16
            amplitudes.append((j * np.sin(k * y)).sum() * 2 / n)
    nu_measured = math.log(amplitudes[0] / amplitudes[1]) / (300 * k * k)
    assert nu_measured == pytest.approx(nu, rel=5e-3)
