"""Storage layouts of the in-place (AA) step (``layout``): where each post-collision population
is kept, and the conversions to and from the canonical layout of host copies."""

from __future__ import annotations

import numpy as np
import pytest

from hcsflow.backends.dns import kernels_cpu, layout
from hcsflow.backends.dns.lattice import OPPOSITE, VELOCITIES


def _places(shape, pushed):
    """Every ``post_slot`` of the box, as flat indices, in the order (q, x, y, z)."""
    nx, ny, nz = shape
    flat = []
    for q in range(19):
        for a in range(nx):
            for b in range(ny):
                for c in range(nz):
                    flat.append(np.ravel_multi_index(
                        layout.post_slot(q, a, b, c, nx, ny, nz, pushed), (19, *shape)))
    return np.array(flat)


@pytest.mark.parametrize("pushed", [True, False], ids=["pushed", "local"])
@pytest.mark.parametrize("shape", [(3, 4, 5), (1, 2, 3)], ids=["3x4x5", "1x2x3"])
def test_post_slot_is_a_bijection_and_agrees_with_canonical(shape, pushed):
    places = _places(shape, pushed)
    assert np.array_equal(np.sort(places), np.arange(19 * np.prod(shape)))
    f = np.random.default_rng(0).random((19, *shape))
    # canonical()[q, x] is the value at post_slot(q, x): same order as _places
    assert np.array_equal(layout.canonical(f, pushed).ravel(), f.ravel()[places])


def test_from_canonical_inverts_canonical_and_the_layouts_differ():
    g = np.random.default_rng(1).random((19, 4, 3, 5)).astype(np.float32)
    pushed = layout.from_canonical(g)
    assert pushed.dtype == g.dtype
    assert np.array_equal(layout.canonical(pushed, True), g)
    assert np.array_equal(layout.canonical(g[OPPOSITE], False), g)
    assert not np.array_equal(pushed, g)


def test_pushed_layout_puts_each_population_where_the_next_pull_reads_it():
    # f*_q(x) sits in slot q of x + c_q, the node it streams to: one pulse at node (1, 1, 1)
    # shows up in each slot q at (1, 1, 1) + c_q.
    g = np.zeros((19, 4, 4, 4))
    g[:, 1, 1, 1] = np.arange(1, 20)
    f = layout.from_canonical(g)
    for q in range(19):
        assert f[q][tuple((1 + VELOCITIES[q]) % 4)] == q + 1


def test_two_steps_in_place_equal_the_same_two_steps_from_a_resumed_canonical_copy():
    # A step from either layout and a restart from the canonical copy in between (what a
    # checkpoint does) give the same bits: the layouts are permutations of one another.
    rng = np.random.default_rng(3)
    g = (1 / 19) * (1 + 0.05 * rng.standard_normal((19, 5, 4, 6)))
    lam_e, lam_o = 1.2, 1.6
    f = kernels_cpu.padded_like(g)
    f[...] = layout.from_canonical(g)
    kernels_cpu.stream_collide(f, lam_e, lam_o, True)
    copy = layout.canonical(f, False)
    kernels_cpu.stream_collide(f, lam_e, lam_o, False)
    kernels_cpu.stream_collide(f, lam_e, lam_o, True)
    resumed = kernels_cpu.padded_like(g)
    resumed[...] = layout.from_canonical(copy)
    kernels_cpu.stream_collide(resumed, lam_e, lam_o, True)
    kernels_cpu.stream_collide(resumed, lam_e, lam_o, False)
    assert np.array_equal(layout.canonical(f, False), layout.canonical(resumed, True))
