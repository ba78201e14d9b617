"""Moving spheres on the lattice: bounce-back, momentum exchange, refill, lubrication, collisions.

All quantities in lattice units (node spacing 1, time step 1, fluid reference density 1). Node
``(i, j, k)`` sits at position ``(i, j, k)``; the box is periodic with sides ``(nx, ny, nz)``.
A node belongs to sphere ``p`` (``owner == p``, a *solid* node) when its minimum-image distance to
the centre ``X_p`` is below the input radius ``a``; other nodes are fluid (``owner == -1``).

Link bounce-back with moving walls (Ladd 1994): for a fluid node ``x`` whose neighbour
``x + c_q`` is solid (a *link*), the population leaving along ``c_q`` comes back along
``c_qbar = -c_q`` as

    f_qbar(x, t+1) = f_q*(x, t) - 6 w_q rho_0 (c_q . u_b),   u_b = V + Omega x (x_b - X),

with ``x_b = x + c_q/2`` the link midpoint and ``rho_0 = 1``. The reflected value is written into
the ``qbar`` slot of the solid node ``x + c_q`` (a ghost slot that the pull-stream of the fluid
node reads). Momentum exchange gives the force on the sphere from this link,

    F = c_q (f_q* + f_qbar) - g u_b (f_q* - f_qbar),

where the second term (``g = 1``) is the Galilean-invariant correction of Wen et al. (2014,
Phys. Rev. E 90, 013303); ``g = 0`` is Ladd's original momentum exchange. The torque is
``(x_b - X) x F``. Without the correction, fluid plus particle momentum is conserved exactly:
the fluid loses exactly ``c_q (f_q* + f_qbar)`` per link.

Covering and uncovering (Aidun, Lu & Ding 1998): a fluid node that a moving sphere covers
hands its momentum ``sum_q f_q c_q`` to the sphere; a solid node that a sphere uncovers is
refilled with ``f^eq(rho_n, u_n)``, with ``rho_n`` the mean density of its fluid neighbours and
``u_n = V + Omega x (x - X)`` the sphere's surface velocity there, and the sphere loses that
momentum ``rho_n u_n``. Mass is not conserved exactly by refill and covering.

Lubrication (Nguyen & Ladd 2002): between spheres of radius ``a`` whose gap ``h = r - 2a`` is
below the cut-off ``h_c`` the under-resolved normal lubrication force is added,

    F_i = -(3 pi mu a^2 / 2) (1/max(h, eps) - 1/h_c) ((V_i - V_j) . n) n,   n = (X_i - X_j)/r,

(``6 pi mu (a_1 a_2/(a_1 + a_2))^2`` for equal spheres), with ``eps`` the roughness cut-off of
the singularity; it is a pair force, so momentum is conserved.

Hard-sphere collisions within a time step (the paper's scheme): positions advance ballistically
over the step; the earliest contact ``|r + v t| = 2a`` of an approaching pair is found, every
sphere moves to that time, the pair collides,

    V_i' = V_i - (1 + e)/2 ((V_i - V_j) . n) n,   V_j' = V_j + (1 + e)/2 ((V_i - V_j) . n) n,

and the search repeats for the rest of the step. Frictionless: spins are not changed.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import prange

from hcsflow.backends.dns.lattice import OPPOSITE, VELOCITIES, WEIGHTS

MAX_EVENTS_PER_PARTICLE = 50
"""Collisions per sphere and time step above which :func:`advance_collisions` gives up."""
PARALLEL_MIN_SPHERES = 16
"""Sphere loops run in parallel (numba ``prange``) from this many spheres on, serially below.

Fixed when the kernels compile. Results do not depend on it: every sphere's share is computed
the same way either way; it only saves the cost of starting threads for small problems."""
PARALLEL_MIN_ROWS = 4096
"""Loops over links or covered nodes run in parallel from this many rows on (as
:data:`PARALLEL_MIN_SPHERES`)."""
PARALLEL_MIN_REFILL = 256
""":func:`refill` runs in parallel from this many nodes on (each reads 18 neighbours)."""


@numba.njit(cache=True, inline="always")
def _wrap(d: float, n: int) -> float:
    """Minimum-image displacement of ``d`` in a periodic length ``n``."""
    return d - n * math.floor(d / n + 0.5)


@numba.njit(cache=True)
def mark_owner(owner, positions, radius):
    """Fill ``owner`` (nx, ny, nz) int32 from scratch: -1 fluid, ``p`` inside sphere ``p``."""
    nx, ny, nz = owner.shape
    owner[:] = -1
    r2 = radius * radius
    m = int(math.ceil(radius)) + 1
    for p in range(positions.shape[0]):
        cx, cy, cz = positions[p, 0], positions[p, 1], positions[p, 2]
        ix, iy, iz = int(math.floor(cx)), int(math.floor(cy)), int(math.floor(cz))
        for i in range(ix - m, ix - m + min(2 * m + 2, nx)):
            dx = _wrap(i - cx, nx)
            for j in range(iy - m, iy - m + min(2 * m + 2, ny)):
                dy = _wrap(j - cy, ny)
                for k in range(iz - m, iz - m + min(2 * m + 2, nz)):
                    dz = _wrap(k - cz, nz)
                    if dx * dx + dy * dy + dz * dz < r2:
                        owner[i % nx, j % ny, k % nz] = p


@numba.njit(cache=True, inline="always")
def _step_index(i: int, n: int) -> int:
    """``i mod n`` for ``-n <= i < 2 n`` (a node index in the box moved by a lattice velocity)."""
    if i < 0:
        return i + n
    if i >= n:
        return i - n
    return i


@numba.njit(cache=True)
def _box_axis(c, m, n):
    """One axis of the box of nodes scanned around the centre coordinate ``c`` (lattice units).

    The box holds the nodes ``i = floor(c) - m + t``, ``t = 0 .. size - 1``, with ``size =
    min(2 m + 2, n)`` (the loops of :func:`mark_owner`). Returns ``(index, offset)``:
    ``index[t + 1] = i mod n`` for ``t = -1 .. size`` (one node of margin on either side, for
    neighbour look-ups) and ``offset[t] = _wrap(i - c, n)``, the minimum-image displacement.
    """
    i0 = int(math.floor(c)) - m
    size = min(2 * m + 2, n)
    index = np.empty(size + 2, np.int64)
    offset = np.empty(size, np.float64)
    for t in range(size + 2):
        index[t] = (i0 + t - 1) % n
    for t in range(size):
        offset[t] = _wrap(i0 + t - c, n)
    return index, offset


@numba.njit(cache=True, inline="always")
def _unflatten(flat: int, ny: int, nz: int) -> tuple[int, int, int]:
    """Node ``(a, b, c)`` of the flat index ``(a ny + b) nz + c``."""
    return flat // (ny * nz), (flat // nz) % ny, flat % nz


@numba.njit(cache=True)
def _uncover_candidates(owner, p, centre, m, r2, out):
    """Nodes of sphere ``p`` in its box (half-width ``m``) no longer inside it, in box order.

    Stores flat indices ``(a ny + b) nz + c`` in ``out`` (as long as the box holds nodes);
    returns their number. Reads ``owner`` only.
    """
    nx, ny, nz = owner.shape
    xi, xo = _box_axis(centre[0], m, nx)
    yi, yo = _box_axis(centre[1], m, ny)
    zi, zo = _box_axis(centre[2], m, nz)
    n = 0
    for ti in range(xo.shape[0]):
        dx = xo[ti]
        dx2 = dx * dx
        a = xi[ti + 1]
        for tj in range(yo.shape[0]):
            dy = yo[tj]
            dxy = dx2 + dy * dy
            b = yi[tj + 1]
            for tk in range(zo.shape[0]):
                c = zi[tk + 1]
                if owner[a, b, c] != p:
                    continue
                dz = zo[tk]
                if dxy + dz * dz >= r2:  # the sum of mark_owner, in the same order
                    out[n] = (a * ny + b) * nz + c
                    n += 1
    return n


@numba.njit(cache=True)
def _cover_candidates(owner, centre, m, r2, out):
    """Fluid nodes inside the sphere at ``centre`` (box half-width ``m``), in box order.

    Stores flat indices in ``out`` (as long as the box holds nodes); returns their number.
    Reads ``owner`` only.
    """
    nx, ny, nz = owner.shape
    xi, xo = _box_axis(centre[0], m, nx)
    yi, yo = _box_axis(centre[1], m, ny)
    zi, zo = _box_axis(centre[2], m, nz)
    n = 0
    for ti in range(xo.shape[0]):
        dx = xo[ti]
        dx2 = dx * dx
        a = xi[ti + 1]
        for tj in range(yo.shape[0]):
            dy = yo[tj]
            dxy = dx2 + dy * dy
            if dxy >= r2:  # rounding is monotonic: dxy + dz^2 >= dxy
                continue
            b = yi[tj + 1]
            for tk in range(zo.shape[0]):
                dz = zo[tk]
                if dxy + dz * dz >= r2:
                    continue
                c = zi[tk + 1]
                if owner[a, b, c] == -1:
                    out[n] = (a * ny + b) * nz + c
                    n += 1
    return n


@numba.njit(cache=True)
def _release(owner, solid, p, flat, n, rows, s):
    """Set the ``n`` nodes ``flat`` of sphere ``p`` fluid; write them as ``rows[s:s + n]``."""
    ny, nz = owner.shape[1], owner.shape[2]
    for t in range(n):
        a, b, c = _unflatten(flat[t], ny, nz)
        owner[a, b, c] = -1
        solid[a, b, c] = 0
        rows[s + t, 0] = a
        rows[s + t, 1] = b
        rows[s + t, 2] = c
        rows[s + t, 3] = p


@numba.njit(parallel=True, cache=True)
def update_owner(owner, solid, positions, radius):
    """Move the solid nodes to the spheres' new ``positions``; return the nodes that changed.

    Returns ``(uncovered, covered)``: int64 arrays of rows ``(i, j, k, p)``; ``uncovered`` were
    solid nodes of ``p`` that are now outside it (set fluid here), ``covered`` are fluid nodes
    now inside ``p`` (set to ``p``). ``solid`` (uint8) is kept equal to ``owner >= 0``. Spheres
    must move less than one lattice unit per call.

    Every sphere uncovers first, so that a node may pass between touching spheres; within each
    pass rows come in sphere order, then box order. The spheres' boxes are scanned (in parallel
    from :data:`PARALLEL_MIN_SPHERES` spheres on) into per-sphere lists, reading ``owner``
    only; uncovered nodes (each owned by one sphere) are then released the same way, covered
    nodes are claimed one sphere after the other (a node inside two spheres goes to the lower
    index). Each list holds as many nodes as a sphere's box, so it cannot overflow.
    """
    nx, ny, nz = owner.shape
    r2 = radius * radius
    m = int(math.ceil(radius)) + 2
    n_p = positions.shape[0]
    side = 2 * m + 2
    cap = max(n_p, 1) * 6 * side * side  # > the surface nodes of every sphere
    per = min(side, nx) * min(side, ny) * min(side, nz)  # the nodes of one sphere's box
    buf = np.empty((n_p, per), np.int64)
    count = np.empty(n_p + 1, np.int64)
    count[0] = 0
    if n_p < PARALLEL_MIN_SPHERES:
        for p in range(n_p):
            count[p + 1] = _uncover_candidates(owner, p, positions[p], m, r2, buf[p])
    else:
        for p in prange(n_p):
            count[p + 1] = _uncover_candidates(owner, p, positions[p], m, r2, buf[p])
    start = np.cumsum(count)
    if start[n_p] >= cap:
        raise RuntimeError("a sphere moved more than one node in a step")
    unc = np.empty((start[n_p], 4), np.int64)
    if n_p < PARALLEL_MIN_SPHERES:
        for p in range(n_p):
            _release(owner, solid, p, buf[p], count[p + 1], unc, start[p])
    else:  # each node has one owner: no two spheres write the same node
        for p in prange(n_p):
            _release(owner, solid, p, buf[p], count[p + 1], unc, start[p])
    if n_p < PARALLEL_MIN_SPHERES:
        for p in range(n_p):
            count[p + 1] = _cover_candidates(owner, positions[p], m, r2, buf[p])
    else:
        for p in prange(n_p):
            count[p + 1] = _cover_candidates(owner, positions[p], m, r2, buf[p])
    total = count.sum()
    cov = np.empty((total, 4), np.int64)
    n_cov = 0
    for p in range(n_p):
        for n in range(count[p + 1]):
            a, b, c = _unflatten(buf[p, n], ny, nz)
            if owner[a, b, c] == -1:
                owner[a, b, c] = p
                solid[a, b, c] = 1
                cov[n_cov, 0] = a
                cov[n_cov, 1] = b
                cov[n_cov, 2] = c
                cov[n_cov, 3] = p
                n_cov += 1
                if n_cov == cap:
                    raise RuntimeError("a sphere moved more than one node in a step")
    if n_cov < total:
        return unc, cov[:n_cov].copy()
    return unc, cov


@numba.njit(cache=True)
def _link_candidates(owner, p, centre, m, shell2, cand_node, cand_mask):
    """Fluid nodes with links into sphere ``p``, in the box order of :func:`build_links`.

    Scans the box of half-width ``m`` around ``centre`` (see :func:`_box_axis`) for fluid nodes
    with squared distance below ``shell2``; a node with at least one neighbour ``x + c_q``
    owned by ``p`` is stored as its box index ``(t_x s_y + t_y) s_z + t_z`` in ``cand_node``
    and the bit mask of those ``q`` in ``cand_mask``. Returns ``(n_nodes, n_links)``;
    ``n_nodes = -1`` when more nodes than ``cand_node`` holds were found (``n_links`` is right
    in any case). Reads ``owner`` only. Boxes up to 60 nodes along z keep, for every row of the
    box, the nodes owned by ``p`` as the bits of one integer, so that the 18 neighbour tests of
    a node are bit tests; larger ones look every neighbour up in ``owner``.
    """
    nx, ny, nz = owner.shape
    xi, xo = _box_axis(centre[0], m, nx)
    yi, yo = _box_axis(centre[1], m, ny)
    zi, zo = _box_axis(centre[2], m, nz)
    sx, sy, sz = xo.shape[0], yo.shape[0], zo.shape[0]
    bitrows = sz + 2 <= 62
    # rows[ti, tj] bit tk: owner[xi[ti], yi[tj], zi[tk]] == p (box plus one node of margin)
    rows = np.zeros((sx + 2, sy + 2) if bitrows else (1, 1), np.int64)
    if bitrows:
        for ti in range(sx + 2):
            a = xi[ti]
            for tj in range(sy + 2):
                b = yi[tj]
                bits = 0
                for tk in range(sz + 2):
                    if owner[a, b, zi[tk]] == p:
                        bits |= 1 << tk
                rows[ti, tj] = bits
    cap = cand_node.shape[0]
    n_nodes = 0
    n_links = 0
    full = False
    for ti in range(sx):
        dx = xo[ti]
        dx2 = dx * dx
        a = xi[ti + 1]
        for tj in range(sy):
            dy = yo[tj]
            dxy = dx2 + dy * dy
            if dxy >= shell2:  # rounding is monotonic: dxy + dz^2 >= dxy
                continue
            if bitrows:
                near = 0
                for u in range(3):
                    for v in range(3):
                        near |= rows[ti + u, tj + v]
                if near == 0:  # no node of p next to this row
                    continue
            b = yi[tj + 1]
            for tk in range(sz):
                dz = zo[tk]
                if dxy + dz * dz >= shell2:
                    continue
                c = zi[tk + 1]
                if owner[a, b, c] != -1:
                    continue
                mask = 0
                for q in range(1, 19):
                    ex = ti + 1 + VELOCITIES[q, 0]
                    ey = tj + 1 + VELOCITIES[q, 1]
                    ez = tk + 1 + VELOCITIES[q, 2]
                    if bitrows:
                        hit = (rows[ex, ey] >> ez) & 1 != 0
                    else:
                        hit = owner[xi[ex], yi[ey], zi[ez]] == p
                    if hit:
                        mask |= 1 << q
                        n_links += 1
                if mask == 0:
                    continue
                if n_nodes < cap:
                    cand_node[n_nodes] = (ti * sy + tj) * sz + tk
                    cand_mask[n_nodes] = mask
                    n_nodes += 1
                else:
                    full = True
    if full:
        return -1, n_links
    return n_nodes, n_links


@numba.njit(cache=True)
def _half_offsets(index, c, n):
    """``out[t, d + 1] = _wrap(index[t + 1] + d/2 - c, n)``, ``d = -1, 0, 1``: link midpoints."""
    size = index.shape[0] - 2
    out = np.empty((size, 3))
    for t in range(size):
        i = index[t + 1]
        for d in range(-1, 2):
            out[t, d + 1] = _wrap(i + 0.5 * d - c, n)
    return out


@numba.njit(cache=True)
def _write_links(p, positions, velocities, omegas, m, shape, cand_node, cand_mask, n_nodes, s,
                 nodes, dirs, part, u_b, r_b):
    """Write the links of sphere ``p`` (candidates of :func:`_link_candidates`) from row ``s``.

    The midpoint offsets ``r_b = _wrap(x + c_q/2 - X)`` are taken from per-axis tables.
    """
    nx, ny, nz = shape
    cx, cy, cz = positions[p, 0], positions[p, 1], positions[p, 2]
    wx, wy, wz = omegas[p, 0], omegas[p, 1], omegas[p, 2]
    vx, vy, vz = velocities[p, 0], velocities[p, 1], velocities[p, 2]
    xi, _ = _box_axis(cx, m, nx)
    yi, _ = _box_axis(cy, m, ny)
    zi, zo = _box_axis(cz, m, nz)
    hx = _half_offsets(xi, cx, nx)
    hy = _half_offsets(yi, cy, ny)
    hz = _half_offsets(zi, cz, nz)
    sy, sz = yi.shape[0] - 2, zo.shape[0]
    for n in range(n_nodes):
        t = cand_node[n]
        tk = t % sz
        tj = (t // sz) % sy
        ti = t // (sz * sy)
        a, b, c = xi[ti + 1], yi[tj + 1], zi[tk + 1]
        mask = cand_mask[n]
        for q in range(1, 19):
            if (mask >> q) & 1 == 0:
                continue
            rx = hx[ti, VELOCITIES[q, 0] + 1]
            ry = hy[tj, VELOCITIES[q, 1] + 1]
            rz = hz[tk, VELOCITIES[q, 2] + 1]
            nodes[s, 0] = a
            nodes[s, 1] = b
            nodes[s, 2] = c
            dirs[s] = q
            part[s] = p
            r_b[s, 0] = rx
            r_b[s, 1] = ry
            r_b[s, 2] = rz
            u_b[s, 0] = vx + wy * rz - wz * ry
            u_b[s, 1] = vy + wz * rx - wx * rz
            u_b[s, 2] = vz + wx * ry - wy * rx
            s += 1


def _link_box(radius: float, shape: tuple[int, int, int]) -> tuple[int, float, int, int]:
    """Box half-width ``m``, squared shell radius, box size and candidate room per sphere."""
    m = int(math.ceil(radius)) + 1
    side = 2 * m + 2
    box = min(side, shape[0]) * min(side, shape[1]) * min(side, shape[2])
    # room for the link nodes of one sphere (about 4 pi a^2); a sphere with more is rescanned
    cap = min(box, int(8.0 * math.pi * (radius + 2.0) ** 2) + 64)
    return m, (radius + 1.5) ** 2, box, cap


@numba.njit(parallel=True, cache=True)
def _find_links(owner, positions, m, shell2, cand_node, cand_mask, n_nodes):
    """First pass of :func:`build_links`: candidates per sphere; returns the link offsets (N+1)."""
    n_p = positions.shape[0]
    counts = np.zeros(n_p + 1, np.int64)
    if n_p < PARALLEL_MIN_SPHERES:
        for p in range(n_p):
            n_nodes[p], counts[p + 1] = _link_candidates(owner, p, positions[p], m, shell2,
                                                         cand_node[p], cand_mask[p])
    else:
        for p in prange(n_p):
            n_nodes[p], counts[p + 1] = _link_candidates(owner, p, positions[p], m, shell2,
                                                         cand_node[p], cand_mask[p])
    return np.cumsum(counts)


@numba.njit(cache=True)
def _fill_sphere(owner, positions, velocities, omegas, m, shell2, box, cand_node, cand_mask,
                 n_nodes, starts, nodes, dirs, part, u_b, r_b, p):
    """The links of sphere ``p`` (second pass of :func:`build_links`)."""
    if n_nodes[p] >= 0:
        _write_links(p, positions, velocities, omegas, m, owner.shape, cand_node[p],
                     cand_mask[p], n_nodes[p], starts[p], nodes, dirs, part, u_b, r_b)
    else:  # more link nodes than ``cap``: scan again with room for the whole box
        node_p = np.empty(box, np.int64)
        mask_p = np.empty(box, np.int32)
        k, _ = _link_candidates(owner, p, positions[p], m, shell2, node_p, mask_p)
        _write_links(p, positions, velocities, omegas, m, owner.shape, node_p, mask_p, k,
                     starts[p], nodes, dirs, part, u_b, r_b)


@numba.njit(parallel=True, cache=True)
def _fill_links(owner, positions, velocities, omegas, m, shell2, box, cand_node, cand_mask,
                n_nodes, starts, nodes, dirs, part, u_b, r_b):
    """Second pass of :func:`build_links`: write every sphere's links from ``starts[p]``."""
    n_p = positions.shape[0]
    if n_p < PARALLEL_MIN_SPHERES:
        for p in range(n_p):
            _fill_sphere(owner, positions, velocities, omegas, m, shell2, box, cand_node,
                         cand_mask, n_nodes, starts, nodes, dirs, part, u_b, r_b, p)
    else:
        for p in prange(n_p):
            _fill_sphere(owner, positions, velocities, omegas, m, shell2, box, cand_node,
                         cand_mask, n_nodes, starts, nodes, dirs, part, u_b, r_b, p)


def build_links(owner, positions, velocities, omegas, radius):
    """All fluid-to-solid links of every sphere.

    Returns ``(nodes, q, particle, u_b, r_b)``: fluid node ``(L, 3)`` int32, direction ``(L,)``
    int32, sphere ``(L,)`` int32, wall velocity at the link midpoint ``(L, 3)`` and the midpoint
    relative to the centre ``(L, 3)`` (float64). Links are grouped by sphere, in sphere order;
    within a sphere by fluid node in box order, then by ``q``. A first pass over the spheres
    finds the fluid nodes (distance below ``a + 1.5``) with neighbours in the sphere and counts
    the links, a second one writes them (both in parallel from :data:`PARALLEL_MIN_SPHERES`
    spheres on). A Python function, so that numpy allocates the arrays (it asks for huge pages
    for large ones: fewer page faults than numba's allocator gives on new memory).
    """
    n_p = positions.shape[0]
    m, shell2, box, cap = _link_box(float(radius), owner.shape)
    cand_node = np.empty((n_p, cap), np.int64)
    cand_mask = np.empty((n_p, cap), np.int32)
    n_nodes = np.empty(n_p, np.int64)
    starts = _find_links(owner, positions, m, shell2, cand_node, cand_mask, n_nodes)
    n_links = int(starts[n_p])
    nodes = np.empty((n_links, 3), np.int32)
    dirs = np.empty(n_links, np.int32)
    part = np.empty(n_links, np.int32)
    u_b = np.empty((n_links, 3), np.float64)
    r_b = np.empty((n_links, 3), np.float64)
    _fill_links(owner, positions, velocities, omegas, m, shell2, box, cand_node, cand_mask,
                n_nodes, starts, nodes, dirs, part, u_b, r_b)
    return nodes, dirs, part, u_b, r_b


@numba.njit(cache=True)
def _bounce(f, nodes, dirs, u_b, galilean, link_force, s):
    """Bounce-back and force of link ``s`` (see :func:`apply_links`)."""
    nx, ny, nz = f.shape[1], f.shape[2], f.shape[3]
    q = dirs[s]
    a, b, c = nodes[s, 0], nodes[s, 1], nodes[s, 2]
    cx, cy, cz = VELOCITIES[q, 0], VELOCITIES[q, 1], VELOCITIES[q, 2]
    ux, uy, uz = u_b[s, 0], u_b[s, 1], u_b[s, 2]
    fq = np.float64(f[q, a, b, c])
    cu = cx * ux + cy * uy + cz * uz
    fb = fq - 6.0 * WEIGHTS[q] * cu
    qb = OPPOSITE[q]
    i = _step_index(a + cx, nx)
    j = _step_index(b + cy, ny)
    k = _step_index(c + cz, nz)
    f[qb, i, j, k] = fb
    fb = np.float64(f[qb, i, j, k])  # the value stored (storage rounding included)
    tot = fq + fb
    dif = galilean * (fq - fb)
    link_force[s, 0] = cx * tot - dif * ux
    link_force[s, 1] = cy * tot - dif * uy
    link_force[s, 2] = cz * tot - dif * uz


@numba.njit(parallel=True, cache=True)
def apply_links(f, nodes, dirs, u_b, galilean, link_force):
    """Bounce back along every link (ghost-slot write) and store each link's force.

    ``link_force[l] = c_q (f_q* + f_qbar) - galilean u_b (f_q* - f_qbar)`` (lattice units,
    momentum per step). ``f`` holds post-collision populations; ``nodes`` must lie in the box.
    Links are independent (each writes its own ghost slot), so they run in parallel.
    """
    n = nodes.shape[0]
    if n < PARALLEL_MIN_ROWS:
        for s in range(n):
            _bounce(f, nodes, dirs, u_b, galilean, link_force, s)
    else:
        for s in prange(n):
            _bounce(f, nodes, dirs, u_b, galilean, link_force, s)


@numba.njit(cache=True)
def sum_link_forces(link_force, r_b, part, n_particles):
    """Per-sphere force and torque ``(F, T)``, each (N, 3), from the link forces.

    Adds the links in list order; over a run of links of one sphere (:func:`build_links`
    groups them so) the running sums stay in registers, which gives the same sums.
    """
    force = np.zeros((n_particles, 3))
    torque = np.zeros((n_particles, 3))
    n_links = part.shape[0]
    s = 0
    while s < n_links:
        p = part[s]
        sfx, sfy, sfz = force[p, 0], force[p, 1], force[p, 2]
        stx, sty, stz = torque[p, 0], torque[p, 1], torque[p, 2]
        while s < n_links and part[s] == p:
            fx, fy, fz = link_force[s, 0], link_force[s, 1], link_force[s, 2]
            rx, ry, rz = r_b[s, 0], r_b[s, 1], r_b[s, 2]
            sfx += fx
            sfy += fy
            sfz += fz
            stx += ry * fz - rz * fy
            sty += rz * fx - rx * fz
            stz += rx * fy - ry * fx
            s += 1
        force[p, 0], force[p, 1], force[p, 2] = sfx, sfy, sfz
        torque[p, 0], torque[p, 1], torque[p, 2] = stx, sty, stz
    return force, torque


@numba.njit(cache=True)
def surface_velocity(positions, velocities, omegas, nodes_p, shape):
    """``u = V + Omega x (x - X)`` at nodes ``nodes_p`` (rows ``i, j, k, p``), (M, 3)."""
    nx, ny, nz = shape
    out = np.empty((nodes_p.shape[0], 3))
    for s in range(nodes_p.shape[0]):
        p = nodes_p[s, 3]
        rx = _wrap(nodes_p[s, 0] - positions[p, 0], nx)
        ry = _wrap(nodes_p[s, 1] - positions[p, 1], ny)
        rz = _wrap(nodes_p[s, 2] - positions[p, 2], nz)
        wx, wy, wz = omegas[p, 0], omegas[p, 1], omegas[p, 2]
        out[s, 0] = velocities[p, 0] + wy * rz - wz * ry
        out[s, 1] = velocities[p, 1] + wz * rx - wx * rz
        out[s, 2] = velocities[p, 2] + wx * ry - wy * rx
    return out


@numba.njit(cache=True)
def _refill_node(f, solid, nodes_p, u_nodes, s):
    """Refill node ``s`` of ``nodes_p`` (see :func:`refill`; its momentum is then read back by
    :func:`_node_momentum`, storage rounding included)."""
    nx, ny, nz = f.shape[1], f.shape[2], f.shape[3]
    a, b, c = nodes_p[s, 0], nodes_p[s, 1], nodes_p[s, 2]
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
            rho_sum += f[r, i, j, k]
    rho = rho_sum / n_fluid if n_fluid > 0 else 1.0
    ux, uy, uz = u_nodes[s, 0], u_nodes[s, 1], u_nodes[s, 2]
    usq = ux * ux + uy * uy + uz * uz
    for q in range(19):
        cu = VELOCITIES[q, 0] * ux + VELOCITIES[q, 1] * uy + VELOCITIES[q, 2] * uz
        f[q, a, b, c] = WEIGHTS[q] * rho * (1.0 + 3.0 * cu + 4.5 * cu * cu - 1.5 * usq)


@numba.njit(parallel=True, cache=True)
def refill(f, solid, nodes_p, u_nodes, momentum):
    """Refill uncovered nodes with ``f^eq(rho_n, u_n)``; ``momentum[s] = rho_n u_n`` (given out).

    ``rho_n`` is the mean density of the node's fluid neighbours (1 when it has none); the nodes
    being refilled do not count, so the result does not depend on their order (the CUDA kernel
    does the same in parallel, and so does this one). ``solid`` must already mark the nodes as
    fluid (:func:`update_owner`); a node covered again in the same step (``solid == 1``) is
    filled as well, and its momentum then goes to the covering sphere (:func:`node_momentum`).
    ``nodes_p`` (rows ``i, j, k, p``) must be distinct nodes inside the box.
    """
    for s in range(nodes_p.shape[0]):
        a, b, c = nodes_p[s, 0], nodes_p[s, 1], nodes_p[s, 2]
        if solid[a, b, c] == 0:
            solid[a, b, c] = 2  # pending: not a fluid neighbour yet
    n = nodes_p.shape[0]
    if n < PARALLEL_MIN_REFILL:
        for s in range(n):
            _refill_node(f, solid, nodes_p, u_nodes, s)
            _node_momentum(f, nodes_p, momentum, s)
    else:  # each node is written only by its own iteration and read by none
        for s in prange(n):
            _refill_node(f, solid, nodes_p, u_nodes, s)
            _node_momentum(f, nodes_p, momentum, s)
    for s in range(nodes_p.shape[0]):
        a, b, c = nodes_p[s, 0], nodes_p[s, 1], nodes_p[s, 2]
        if solid[a, b, c] == 2:
            solid[a, b, c] = 0


@numba.njit(cache=True)
def _node_momentum(f, nodes_p, momentum, s):
    """``momentum[s] = sum_q f_q c_q`` at node ``s`` of ``nodes_p``."""
    a, b, c = nodes_p[s, 0], nodes_p[s, 1], nodes_p[s, 2]
    mx = 0.0
    my = 0.0
    mz = 0.0
    for q in range(19):
        v = np.float64(f[q, a, b, c])
        mx += v * VELOCITIES[q, 0]
        my += v * VELOCITIES[q, 1]
        mz += v * VELOCITIES[q, 2]
    momentum[s, 0] = mx
    momentum[s, 1] = my
    momentum[s, 2] = mz


@numba.njit(parallel=True, cache=True)
def node_momentum(f, nodes_p, momentum):
    """``momentum[s] = sum_q f_q c_q`` at the covered nodes ``nodes_p`` (taken by the sphere)."""
    n = nodes_p.shape[0]
    if n < PARALLEL_MIN_ROWS:
        for s in range(n):
            _node_momentum(f, nodes_p, momentum, s)
    else:
        for s in prange(n):
            _node_momentum(f, nodes_p, momentum, s)


@numba.njit(cache=True)
def lubrication_forces(positions, velocities, radius, mu, h_cut, eps, box):
    """Normal lubrication force on every sphere, (N, 3) (pair sum, zero total).

    ``F_i = -(3 pi mu a^2/2) (1/max(h, eps) - 1/h_cut) ((V_i - V_j).n) n`` for ``h < h_cut``.
    """
    n = positions.shape[0]
    force = np.zeros((n, 3))
    coef = 1.5 * math.pi * mu * radius * radius
    reach = 2.0 * radius + h_cut
    for i in range(n):
        for j in range(i + 1, n):
            rx = _wrap(positions[i, 0] - positions[j, 0], box[0])
            if abs(rx) >= reach:
                continue
            ry = _wrap(positions[i, 1] - positions[j, 1], box[1])
            rz = _wrap(positions[i, 2] - positions[j, 2], box[2])
            r = math.sqrt(rx * rx + ry * ry + rz * rz)
            h = r - 2.0 * radius
            if h >= h_cut:
                continue
            nx_, ny_, nz_ = rx / r, ry / r, rz / r
            vn = ((velocities[i, 0] - velocities[j, 0]) * nx_
                  + (velocities[i, 1] - velocities[j, 1]) * ny_
                  + (velocities[i, 2] - velocities[j, 2]) * nz_)
            mag = -coef * (1.0 / max(h, eps) - 1.0 / h_cut) * vn
            force[i, 0] += mag * nx_
            force[i, 1] += mag * ny_
            force[i, 2] += mag * nz_
            force[j, 0] -= mag * nx_
            force[j, 1] -= mag * ny_
            force[j, 2] -= mag * nz_
    return force


@numba.njit(cache=True)
def _earliest_contact(positions, velocities, sigma, box, horizon):
    """Earliest contact time ``t >= 0`` of an approaching pair and the pair; ``inf`` if none.

    Pairs whose x separation exceeds ``sigma`` plus twice the largest speed times ``horizon``
    (with a safety margin) cannot touch before ``horizon`` and are skipped: the result is the
    same whenever the earliest contact is before ``horizon``, and ``t > horizon`` otherwise.
    """
    n = positions.shape[0]
    t_min = np.inf
    pi = -1
    pj = -1
    s2 = sigma * sigma
    v2_max = 0.0
    for i in range(n):
        v2_max = max(v2_max, velocities[i, 0] ** 2 + velocities[i, 1] ** 2
                     + velocities[i, 2] ** 2)
    reach = (sigma + 2.0 * math.sqrt(v2_max) * horizon) * (1.0 + 1e-6) + 1e-6
    for i in range(n):
        for j in range(i + 1, n):
            rx = _wrap(positions[i, 0] - positions[j, 0], box[0])
            if abs(rx) >= reach:
                continue
            ry = _wrap(positions[i, 1] - positions[j, 1], box[1])
            rz = _wrap(positions[i, 2] - positions[j, 2], box[2])
            vx = velocities[i, 0] - velocities[j, 0]
            vy = velocities[i, 1] - velocities[j, 1]
            vz = velocities[i, 2] - velocities[j, 2]
            b = rx * vx + ry * vy + rz * vz
            if b >= 0.0:
                continue
            v2 = vx * vx + vy * vy + vz * vz
            r2 = rx * rx + ry * ry + rz * rz
            c = r2 - s2
            if c <= 0.0:  # touching (round-off) and approaching: collide now
                t = 0.0
            else:
                disc = b * b - v2 * c
                if disc <= 0.0:
                    continue
                t = c / (-b + math.sqrt(disc))  # = (-b - sqrt(disc))/v2, without cancellation
            if t < t_min:
                t_min = t
                pi = i
                pj = j
    return t_min, pi, pj


@numba.njit(cache=True)
def advance_collisions(positions, velocities, dt, sigma, restitution, box):
    """Move spheres by ``dt`` with hard-sphere collisions at contact distance ``sigma``.

    Event-driven within the step: find the earliest contact, move everyone to it, apply the
    restitution rule, repeat. Positions are wrapped into the box. Returns the number of
    collisions; raises when more than ``MAX_EVENTS_PER_PARTICLE * N`` occur in one step
    (inelastic collapse).
    """
    n = positions.shape[0]
    remaining = dt
    events = 0
    max_events = MAX_EVENTS_PER_PARTICLE * max(n, 1)
    while True:
        t, i, j = _earliest_contact(positions, velocities, sigma, box, remaining)
        if t > remaining:
            t = remaining
            i = -1
        for p in range(n):
            for a in range(3):
                positions[p, a] += velocities[p, a] * t
        remaining -= t
        if i < 0:
            break
        rx = _wrap(positions[i, 0] - positions[j, 0], box[0])
        ry = _wrap(positions[i, 1] - positions[j, 1], box[1])
        rz = _wrap(positions[i, 2] - positions[j, 2], box[2])
        r = math.sqrt(rx * rx + ry * ry + rz * rz)
        nx_, ny_, nz_ = rx / r, ry / r, rz / r
        vn = ((velocities[i, 0] - velocities[j, 0]) * nx_
              + (velocities[i, 1] - velocities[j, 1]) * ny_
              + (velocities[i, 2] - velocities[j, 2]) * nz_)
        dv = 0.5 * (1.0 + restitution) * vn
        velocities[i, 0] -= dv * nx_
        velocities[i, 1] -= dv * ny_
        velocities[i, 2] -= dv * nz_
        velocities[j, 0] += dv * nx_
        velocities[j, 1] += dv * ny_
        velocities[j, 2] += dv * nz_
        events += 1
        if events > max_events:
            raise RuntimeError("too many collisions in one time step (inelastic collapse)")
    for p in range(n):
        for a in range(3):
            positions[p, a] -= box[a] * math.floor(positions[p, a] / box[a])
    return events


def check_no_overlap(positions: np.ndarray, sigma: float, box: np.ndarray,
                     tol: float = 1e-9) -> float:
    """Smallest centre distance divided by ``sigma``; ValueError if below ``1 - tol``."""
    r = positions[:, None, :] - positions[None, :, :]
    r -= box * np.round(r / box)
    dist = np.sqrt((r * r).sum(-1))
    np.fill_diagonal(dist, np.inf)
    ratio = float(dist.min() / sigma) if positions.shape[0] > 1 else math.inf
    if ratio < 1.0 - tol:
        raise ValueError(f"spheres overlap: smallest distance/contact distance = {ratio:.6g} < 1")
    return ratio
