"""Sphere pairs of the DNS on an NVIDIA GPU: a cell list, lubrication and collisions over it.

Lattice units (node spacing 1, time step 1). Once per step, before the forces, the spheres are
binned into cells of side at least ``cutoff`` (:class:`DeviceCells`: :func:`cell_grid`,
:func:`cell_clear`, :func:`cell_bin`, :func:`cell_starts`, :func:`cell_fill`), with

    cutoff = max(contact_reach(sigma, v_lim, dt), lubrication_reach(2 a, h_c)),
    v_lim = 1.25 v_max + 1e-6,

``v_max`` the largest sphere speed before the step's kick: the reach of
:func:`.contacts.contact_reach` for spheres up to ``v_lim`` fast (a pair farther apart cannot touch
within the step) and the lubrication range of :func:`.contacts.lubrication_forces`. So every
pair that can interact is in one of the 27 cells around each sphere's cell, and the cost of a
step's pair searches grows with the number of spheres, not its square.

- :func:`total_forces` sums each sphere's lubrication over the spheres in its 27 cells, in the
  order of the sphere index (as over all spheres: the same bits);
- :func:`collisions` (one block, event-driven as :func:`.contacts.advance_collisions`) finds
  the earliest contact among the pairs in neighbouring cells; ties go to the first pair in
  ``(i, j)`` order, so the result does not depend on the order the cells list their spheres. If
  a sphere is faster than ``v_lim`` (after the kick, or after a collision) the rest of the step
  searches every pair, as the CPU then rebuilds its pair list: the same contacts.

With fewer than three cells along an axis every pair is searched. ``counters[2]`` counts the
pairs examined by the collision searches (the test that the search is linear in N).
"""

from __future__ import annotations

import math

import numba
from numba import cuda, float64, int32, int64

from hcsflow.backends.dns.contacts import (
    collide_pair,
    contact_reach,
    lubrication_pair,
    pair_contact_time,
)
from hcsflow.backends.dns.solid_map import _wrap

_lub_pair_cuda = cuda.jit(device=True)(lubrication_pair.py_func)
_contact_time_cuda = cuda.jit(device=True)(pair_contact_time.py_func)
_collide_pair_cuda = cuda.jit(device=True)(collide_pair.py_func)
_wrap_cuda = cuda.jit(device=True, inline=True)(_wrap.py_func)

COLLISION_THREADS = 8 if numba.config.ENABLE_CUDASIM else 128
"""Threads of the one block that runs the event-driven collisions of a step (fewer in numba's
simulator, which runs every thread as a Python thread; the result does not depend on it)."""

GRID_THREADS = 8 if numba.config.ENABLE_CUDASIM else 256
"""Threads of the one block that sizes the cells and of the one that scans their counts."""

MAX_NEAR = 64
"""Spheres within the lubrication range of one sphere that :func:`total_forces` sorts (equal
spheres touch at most 12; beyond ``MAX_NEAR`` it sums over every sphere, the same result)."""

SPEED_MARGIN = 1.25
"""``v_lim / v_max``: how much faster than before the kick a sphere may get in a step before
the collision search falls back to every pair."""


def cell_capacity(box: tuple[float, float, float], sigma: float) -> tuple[int, int, int]:
    """Most cells per axis any step can use (the cutoff is at least the contact distance)."""
    return tuple(max(1, int(b // sigma)) for b in box)


@cuda.jit(device=True, inline=True)
def _cell_axis(x, box, n):
    c = int(math.floor(x / (box / n)))
    c = c % n
    return c + n if c < 0 else c


@cuda.jit
def cell_grid(vel, sigma, dt, lub_range, bx, by, bz, cap, grid, geom):
    """One block: ``geom = (cutoff, v_lim)``, ``grid = (nx, ny, nz, usable)`` of the cells."""
    tid = cuda.threadIdx.x
    nth = cuda.blockDim.x
    buf = cuda.shared.array(GRID_THREADS, float64)
    v2 = 0.0
    i = tid
    while i < vel.shape[0]:
        s = vel[i, 0] * vel[i, 0] + vel[i, 1] * vel[i, 1] + vel[i, 2] * vel[i, 2]
        if s > v2:
            v2 = s
        i += nth
    buf[tid] = v2
    cuda.syncthreads()
    if tid == 0:
        m = buf[0]
        for k in range(1, nth):
            if buf[k] > m:
                m = buf[k]
        v_lim = SPEED_MARGIN * math.sqrt(m) + 1e-6
        reach = contact_reach(sigma, v_lim, dt)
        cutoff = reach if reach > lub_range else lub_range
        geom[0] = cutoff
        geom[1] = v_lim
        usable = 1
        for a in range(3):
            b = bx if a == 0 else (by if a == 1 else bz)
            n = int(b // cutoff)
            if n > cap[a]:
                n = cap[a]
            if n < 3:
                usable = 0
            grid[a] = n if n > 0 else 1
        grid[3] = usable


@cuda.jit
def cell_clear(counts):
    """``counts = 0`` (one thread per cell of the largest grid)."""
    k = cuda.grid(1)
    if k < counts.shape[0]:
        counts[k] = 0


@cuda.jit
def cell_bin(pos, grid, bx, by, bz, cell_of, counts):
    """``cell_of[i]`` the cell of sphere ``i``; ``counts[k]`` the spheres of cell ``k``."""
    i = cuda.grid(1)
    if i >= pos.shape[0] or grid[3] == 0:
        return
    nx, ny, nz = grid[0], grid[1], grid[2]
    k = ((_cell_axis(pos[i, 0], bx, nx) * ny + _cell_axis(pos[i, 1], by, ny)) * nz
         + _cell_axis(pos[i, 2], bz, nz))
    cell_of[i] = k
    cuda.atomic.add(counts, k, 1)


@cuda.jit
def cell_starts(grid, counts, starts, cursor):
    """One block: ``starts`` the exclusive sum of ``counts`` (cell ``k``'s spheres are
    ``members[starts[k]:starts[k + 1]]``); ``cursor`` a copy of it for :func:`cell_fill`."""
    tid = cuda.threadIdx.x
    nth = cuda.blockDim.x
    part = cuda.shared.array(GRID_THREADS, int64)
    if grid[3] == 0:
        return
    n = grid[0] * grid[1] * grid[2]
    chunk = (n + nth - 1) // nth
    lo = tid * chunk
    hi = lo + chunk
    if hi > n:
        hi = n
    s = 0
    for k in range(lo, hi):
        s += counts[k]
    part[tid] = s
    cuda.syncthreads()
    if tid == 0:
        run = 0
        for k in range(nth):
            v = part[k]
            part[k] = run
            run += v
        starts[n] = run
    cuda.syncthreads()
    s = part[tid]
    for k in range(lo, hi):
        starts[k] = s
        cursor[k] = s
        s += counts[k]


@cuda.jit
def cell_fill(grid, cell_of, cursor, members):
    """Each sphere into its cell's range of ``members`` (in any order)."""
    i = cuda.grid(1)
    if i >= cell_of.shape[0] or grid[3] == 0:
        return
    members[cuda.atomic.add(cursor, cell_of[i], 1)] = i


@cuda.jit(device=True, inline=True)
def _neighbour_cell(grid, k, d):
    """Cell ``d`` (0..26) of the 27 around cell ``k`` (periodic)."""
    nx, ny, nz = grid[0], grid[1], grid[2]
    cz = k % nz
    cy = (k // nz) % ny
    cx = k // (nz * ny)
    cx = (cx + d // 9 - 1 + nx) % nx
    cy = (cy + (d // 3) % 3 - 1 + ny) % ny
    cz = (cz + d % 3 - 1 + nz) % nz
    return (cx * ny + cy) * nz + cz


@cuda.jit
def total_forces(pos, vel, force, pforce, out, radius, mu, h_cut, eps, bx, by, bz, lub,
                 lub_range, grid, cell_of, starts, members):
    """``out[i] = (F_hyd + F_ext) + F_lub``, lubrication summed over the spheres within
    ``lub_range`` of ``i`` in the order of their index: the sum over every sphere without its
    zero terms (the same bits)."""
    i = cuda.grid(1)
    n = pos.shape[0]
    if i >= n:
        return
    lx = 0.0
    ly = 0.0
    lz = 0.0
    if lub:
        near = cuda.local.array(MAX_NEAR, int32)
        count = 0
        if grid[3] != 0:
            k0 = cell_of[i]
            for d in range(27):
                k = _neighbour_cell(grid, k0, d)
                for s in range(starts[k], starts[k + 1]):
                    j = members[s]
                    if j == i:
                        continue
                    rx = _wrap_cuda(pos[i, 0] - pos[j, 0], bx)
                    ry = _wrap_cuda(pos[i, 1] - pos[j, 1], by)
                    rz = _wrap_cuda(pos[i, 2] - pos[j, 2], bz)
                    if rx * rx + ry * ry + rz * rz >= lub_range * lub_range:
                        continue
                    if count == MAX_NEAR:
                        count = MAX_NEAR + 1
                        break
                    t = count  # insertion in index order
                    while t > 0 and near[t - 1] > j:
                        near[t] = near[t - 1]
                        t -= 1
                    near[t] = j
                    count += 1
                if count > MAX_NEAR:
                    break
        if grid[3] != 0 and count <= MAX_NEAR:
            for t in range(count):
                fx, fy, fz = _lub_pair_cuda(pos, vel, i, near[t], radius, mu, h_cut, eps, bx,
                                            by, bz)
                lx += fx
                ly += fy
                lz += fz
        else:
            for j in range(n):
                if j != i:
                    fx, fy, fz = _lub_pair_cuda(pos, vel, i, j, radius, mu, h_cut, eps, bx, by,
                                                bz)
                    lx += fx
                    ly += fy
                    lz += fz
    out[i, 0] = force[i, 0] + pforce[i, 0]
    out[i, 1] = force[i, 1] + pforce[i, 1]
    out[i, 2] = force[i, 2] + pforce[i, 2]
    if lub:
        out[i, 0] = out[i, 0] + lx
        out[i, 1] = out[i, 1] + ly
        out[i, 2] = out[i, 2] + lz


@cuda.jit(device=True, inline=True)
def _speed2(vel, i):
    return vel[i, 0] * vel[i, 0] + vel[i, 1] * vel[i, 1] + vel[i, 2] * vel[i, 2]


@cuda.jit(device=True, inline=True)
def _consider(pos, vel, i, j, s2, bx, by, bz, t_min, bi, bj):
    """The earlier of the pair ``(i, j)``'s contact and the best so far ``(t_min, bi, bj)``;
    a tie goes to the first pair in ``(i, j)`` order (``i`` is the thread's latest sphere)."""
    t = _contact_time_cuda(pos, vel, i, j, s2, bx, by, bz)
    if t < t_min or (t == t_min and bi == i and j < bj):
        return t, i, j
    return t_min, bi, bj


@cuda.jit
def collisions(pos, vel, dt, s2, restitution, bx, by, bz, max_events, counters, grid, geom,
               cell_of, starts, members):
    """Ballistic motion over ``dt`` with event-driven hard-sphere collisions (one block).

    :func:`.contacts.advance_collisions` on the device: each thread scans the candidate pairs
    ``(i, j)``, ``j > i``, of its spheres ``i`` (those in the 27 cells around ``i``'s, or every
    ``j`` when the cells are not usable or a sphere got faster than ``v_lim``); the earliest
    contact (ties to the first pair in ``(i, j)`` order, as on the CPU) is applied by thread 0;
    positions are wrapped at the end. ``counters[0]`` counts collisions, ``counters[1]`` is set
    to 1 on an inelastic collapse (more than ``max_events`` in the step), ``counters[2]`` adds
    the pairs examined.
    """
    tid = cuda.threadIdx.x
    nth = cuda.blockDim.x
    st = cuda.shared.array(COLLISION_THREADS, float64)
    si = cuda.shared.array(COLLISION_THREADS, int32)
    sj = cuda.shared.array(COLLISION_THREADS, int32)
    flag = cuda.shared.array(1, int32)
    n = pos.shape[0]
    v_lim2 = geom[1] * geom[1]
    fast = 0  # any sphere faster than v_lim after the kick: every pair
    p = tid
    while p < n:
        if _speed2(vel, p) > v_lim2:
            fast = 1
        p += nth
    si[tid] = fast
    cuda.syncthreads()
    if tid == 0:
        every = 1 if grid[3] == 0 else 0
        for k in range(nth):
            if si[k] != 0:
                every = 1
        flag[0] = every
    cuda.syncthreads()
    remaining = dt
    events = 0
    examined = 0
    while True:
        t_min = math.inf
        bi = -1
        bj = -1
        every = flag[0]
        i = tid
        while i < n:
            if every != 0:
                for j in range(i + 1, n):
                    t_min, bi, bj = _consider(pos, vel, i, j, s2, bx, by, bz, t_min, bi, bj)
                    examined += 1
            else:
                k0 = cell_of[i]
                for d in range(27):
                    k = _neighbour_cell(grid, k0, d)
                    for s in range(starts[k], starts[k + 1]):
                        j = members[s]
                        if j <= i:
                            continue
                        t_min, bi, bj = _consider(pos, vel, i, j, s2, bx, by, bz, t_min, bi,
                                                  bj)
                        examined += 1
            i += nth
        st[tid] = t_min
        si[tid] = bi
        sj[tid] = bj
        cuda.syncthreads()
        if tid == 0:
            for k in range(1, nth):
                tk = st[k]
                if tk < st[0] or (tk == st[0] and si[k] >= 0 and (
                        si[k] < si[0] or (si[k] == si[0] and sj[k] < sj[0]))):
                    st[0] = tk
                    si[0] = si[k]
                    sj[0] = sj[k]
        cuda.syncthreads()
        t = st[0]
        ci = si[0]
        cj = sj[0]
        if t > remaining:
            t = remaining
            ci = -1
        p = tid
        while p < n:
            pos[p, 0] += vel[p, 0] * t
            pos[p, 1] += vel[p, 1] * t
            pos[p, 2] += vel[p, 2] * t
            p += nth
        remaining -= t
        cuda.syncthreads()
        if ci < 0:
            break
        if tid == 0:
            _collide_pair_cuda(pos, vel, ci, cj, restitution, bx, by, bz)
            if _speed2(vel, ci) > v_lim2 or _speed2(vel, cj) > v_lim2:
                flag[0] = 1
        events += 1
        cuda.syncthreads()
        if events > max_events:
            if tid == 0:
                counters[1] = 1
            break
    p = tid
    while p < n:
        pos[p, 0] -= bx * math.floor(pos[p, 0] / bx)
        pos[p, 1] -= by * math.floor(pos[p, 1] / by)
        pos[p, 2] -= bz * math.floor(pos[p, 2] / bz)
        p += nth
    cuda.atomic.add(counters, 2, examined)
    if tid == 0:
        counters[0] += events


class DeviceCells:
    """The cell list's device arrays for ``n_p`` spheres in a box ``box`` (lattice units)."""

    def __init__(self, n_p: int, box: tuple[float, float, float], sigma: float) -> None:
        import numpy as np

        self.cap = cell_capacity(box, sigma)
        n_cells = self.cap[0] * self.cap[1] * self.cap[2]
        self.box = tuple(float(b) for b in box)
        self.d_cap = cuda.to_device(np.array(self.cap, np.int64))
        self.grid = cuda.to_device(np.zeros(4, np.int64))
        self.geom = cuda.to_device(np.zeros(2))
        self.cell_of = cuda.to_device(np.zeros(max(n_p, 1), np.int64))
        self.counts = cuda.to_device(np.zeros(n_cells, np.int64))
        self.starts = cuda.to_device(np.zeros(n_cells + 1, np.int64))
        self.cursor = cuda.to_device(np.zeros(n_cells, np.int64))
        self.members = cuda.to_device(np.zeros(max(n_p, 1), np.int64))
        self.n_cells = n_cells
        self.n_p = n_p

    def build(self, pos, vel, sigma: float, dt: float, lub_range: float) -> None:
        """Bin the spheres at ``pos`` for a step of ``dt`` with velocities ``vel``."""
        from hcsflow.backends.dns.kernels_cuda import THREADS, blocks

        bx, by, bz = self.box
        cell_grid[1, GRID_THREADS](vel, sigma, dt, lub_range, bx, by, bz, self.d_cap,
                                   self.grid, self.geom)
        cell_clear[blocks(self.n_cells), THREADS](self.counts)
        cell_bin[blocks(self.n_p), THREADS](pos, self.grid, bx, by, bz, self.cell_of,
                                            self.counts)
        cell_starts[1, GRID_THREADS](self.grid, self.counts, self.starts, self.cursor)
        cell_fill[blocks(self.n_p), THREADS](self.grid, self.cell_of, self.cursor,
                                             self.members)

    def lists(self) -> tuple:
        """The arguments the pair kernels take after their own: grid, (geom,) cells."""
        return self.grid, self.cell_of, self.starts, self.members
