"""Covering and uncovering of nodes by moving spheres: refill and node momentum.

All quantities in lattice units (node spacing 1, time step 1, fluid reference density 1); the
nodes come from :func:`.solid_map.update_owner` as rows ``(i, j, k, p)``.

Covering and uncovering (Aidun, Lu & Ding 1998): a fluid node that a moving sphere covers
hands its momentum ``sum_q f_q c_q`` to the sphere; a solid node that a sphere uncovers is
refilled with ``f^eq(rho_n, u_n)``,

    f^eq_q = w_q rho_n (1 + 3 c_q.u_n + 4.5 (c_q.u_n)^2 - 1.5 u_n^2),

with ``rho_n`` the mean density of its fluid neighbours and ``u_n = V + Omega x (x - X)`` the
sphere's surface velocity there (:func:`surface_velocity`), and the sphere loses that momentum
``rho_n u_n``. Mass is not conserved exactly by refill and covering.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import prange

from hcsflow.backends.dns.lattice import VELOCITIES, WEIGHTS
from hcsflow.backends.dns.layout import post_slot
from hcsflow.backends.dns.solid_map import PARALLEL_MIN_ROWS, _step_index, _wrap

PARALLEL_MIN_REFILL = 256
""":func:`refill` runs in parallel from this many nodes on (each reads 18 neighbours)."""


@numba.njit(cache=True, inline="always")
def surface_velocity_at(positions, velocities, omegas, p, a, b, c, nx, ny, nz):
    """``u = V + Omega x (x - X)`` of sphere ``p`` at node ``(a, b, c)``, a tuple."""
    rx = _wrap(a - positions[p, 0], nx)
    ry = _wrap(b - positions[p, 1], ny)
    rz = _wrap(c - positions[p, 2], nz)
    wx, wy, wz = omegas[p, 0], omegas[p, 1], omegas[p, 2]
    return (velocities[p, 0] + wy * rz - wz * ry, velocities[p, 1] + wz * rx - wx * rz,
            velocities[p, 2] + wx * ry - wy * rx)


@numba.njit(cache=True)
def surface_velocity(positions, velocities, omegas, nodes_p, shape):
    """``u = V + Omega x (x - X)`` at nodes ``nodes_p`` (rows ``i, j, k, p``), (M, 3)."""
    nx, ny, nz = shape
    out = np.empty((nodes_p.shape[0], 3))
    for s in range(nodes_p.shape[0]):
        ux, uy, uz = surface_velocity_at(positions, velocities, omegas, nodes_p[s, 3],
                                         nodes_p[s, 0], nodes_p[s, 1], nodes_p[s, 2],
                                         nx, ny, nz)
        out[s, 0] = ux
        out[s, 1] = uy
        out[s, 2] = uz
    return out


@numba.njit(cache=True, inline="always")
def refill_core(f, solid, a, b, c, ux, uy, uz, pushed):
    """Refill node ``(a, b, c)`` with ``f^eq(rho_n, u)``, ``rho_n`` the mean density of its
    neighbours with ``solid == 0`` (1 if none). Populations where ``f``'s layout keeps them
    (:func:`.layout.post_slot`). The one definition (CPU and CUDA)."""
    nx, ny, nz = f.shape[1], f.shape[2], f.shape[3]
    rho_sum = 0.0
    n_fluid = 0
    for q in range(1, 19):
        i = _step_index(a + VELOCITIES[q, 0], nx)
        j = _step_index(b + VELOCITIES[q, 1], ny)
        k = _step_index(c + VELOCITIES[q, 2], nz)
        if solid[i, j, k] != 0:
            continue
        n_fluid += 1
        for r in range(19):
            s, ii, jj, kk = post_slot(r, i, j, k, nx, ny, nz, pushed)
            rho_sum += f[s, ii, jj, kk]
    rho = rho_sum / n_fluid if n_fluid > 0 else 1.0
    usq = ux * ux + uy * uy + uz * uz
    for q in range(19):
        cu = VELOCITIES[q, 0] * ux + VELOCITIES[q, 1] * uy + VELOCITIES[q, 2] * uz
        s, ii, jj, kk = post_slot(q, a, b, c, nx, ny, nz, pushed)
        f[s, ii, jj, kk] = WEIGHTS[q] * rho * (1.0 + 3.0 * cu + 4.5 * cu * cu - 1.5 * usq)


@numba.njit(cache=True, inline="always")
def momentum_core(f, a, b, c, pushed):
    """``sum_q f*_q c_q`` at node ``(a, b, c)`` (float64), a tuple. The one definition."""
    nx, ny, nz = f.shape[1], f.shape[2], f.shape[3]
    mx = 0.0
    my = 0.0
    mz = 0.0
    for q in range(19):
        s, i, j, k = post_slot(q, a, b, c, nx, ny, nz, pushed)
        v = np.float64(f[s, i, j, k])
        mx += v * VELOCITIES[q, 0]
        my += v * VELOCITIES[q, 1]
        mz += v * VELOCITIES[q, 2]
    return mx, my, mz


@numba.njit(cache=True, inline="always")
def _refill_node(f, solid, nodes_p, u_nodes, pushed, s):
    """Refill node ``s`` of ``nodes_p`` (see :func:`refill`; its momentum is then read back by
    :func:`_node_momentum`, storage rounding included)."""
    refill_core(f, solid, nodes_p[s, 0], nodes_p[s, 1], nodes_p[s, 2], u_nodes[s, 0],
                u_nodes[s, 1], u_nodes[s, 2], pushed)


@numba.njit(parallel=True, cache=True)
def refill(f, solid, nodes_p, u_nodes, pushed, momentum):
    """Refill uncovered nodes with ``f^eq(rho_n, u_n)``; ``momentum[s] = rho_n u_n`` (given out).

    ``rho_n`` is the mean density of the node's fluid neighbours (1 when it has none); the nodes
    being refilled do not count, so the result does not depend on their order (the CUDA kernel
    does the same in parallel, and so does this one). ``solid`` must already mark the nodes as
    fluid (:func:`.solid_map.update_owner`); a node covered again in the same step (``solid == 1``)
    is filled as well, and its momentum then goes to the covering sphere (:func:`node_momentum`).
    ``nodes_p`` (rows ``i, j, k, p``) must be distinct nodes inside the box; ``f`` is in the
    layout ``pushed`` (:mod:`.layout`).
    """
    for s in range(nodes_p.shape[0]):
        a, b, c = nodes_p[s, 0], nodes_p[s, 1], nodes_p[s, 2]
        if solid[a, b, c] == 0:
            solid[a, b, c] = 2  # pending: not a fluid neighbour yet
    n = nodes_p.shape[0]
    if n < PARALLEL_MIN_REFILL:
        for s in range(n):
            _refill_node(f, solid, nodes_p, u_nodes, pushed, s)
            _node_momentum(f, nodes_p, pushed, momentum, s)
    else:  # each node writes only its own places, which no other node reads
        for s in prange(n):
            _refill_node(f, solid, nodes_p, u_nodes, pushed, s)
            _node_momentum(f, nodes_p, pushed, momentum, s)
    for s in range(nodes_p.shape[0]):
        a, b, c = nodes_p[s, 0], nodes_p[s, 1], nodes_p[s, 2]
        if solid[a, b, c] == 2:
            solid[a, b, c] = 0


@numba.njit(cache=True, inline="always")
def _node_momentum(f, nodes_p, pushed, momentum, s):
    """``momentum[s] = sum_q f*_q c_q`` at node ``s`` of ``nodes_p``."""
    mx, my, mz = momentum_core(f, nodes_p[s, 0], nodes_p[s, 1], nodes_p[s, 2], pushed)
    momentum[s, 0] = mx
    momentum[s, 1] = my
    momentum[s, 2] = mz


@numba.njit(parallel=True, cache=True)
def node_momentum(f, nodes_p, pushed, momentum):
    """``momentum[s] = sum_q f_q c_q`` at the covered nodes ``nodes_p`` (taken by the sphere)."""
    n = nodes_p.shape[0]
    if n < PARALLEL_MIN_ROWS:
        for s in range(n):
            _node_momentum(f, nodes_p, pushed, momentum, s)
    else:
        for s in prange(n):
            _node_momentum(f, nodes_p, pushed, momentum, s)
