"""The particle coupling of the DNS on an NVIDIA GPU (numba.cuda): :class:`DeviceParticles`.

Links and bounce-back, lubrication, event-driven collisions (over a cell list,
:mod:`.pairs_cuda`), the solid map with refill and
covering, drift removal, with no copy between host and device in a step; bounce-back,
lubrication, contacts, collisions, refill and node momentum run the CPU's per-link, per-pair
and per-node functions, compiled as device functions, so that the CPU and the GPU give the same
numbers to round-off (checked in numba's CUDA simulator). The fluid kernels are
:mod:`.kernels_cuda`. Importing this module needs a working ``numba.cuda`` (a GPU with its
driver, or the simulator).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import cuda, float64

from hcsflow.backends.dns.bounce_back import (
    _link_box,
    bounce_core,
    link_midpoint,
    link_torque,
    wall_velocity,
)
from hcsflow.backends.dns.contacts import MAX_EVENTS_PER_PARTICLE, lubrication_reach
from hcsflow.backends.dns.covering import (
    momentum_core,
    refill_core,
    surface_velocity_at,
)
from hcsflow.backends.dns.kernels_cuda import _CX, _CY, _CZ, THREADS, _shift_node, blocks
from hcsflow.backends.dns.layout import post_slot
from hcsflow.backends.dns.pairs_cuda import (
    COLLISION_THREADS,
    DeviceCells,
    collisions,
    total_forces,
)
from hcsflow.backends.dns.solid_map import _unflatten, _wrap

# --- particles, links and the solid map on the device ---------------------------------------
# The box of half-width m around sphere p is the box of the CPU's link search and solid-map
# update (:func:`.solid_map._box_axis`): node t = (ti sy + tj) sz + tk of it is at
# i = floor(X) - m + ti (periodic). Kernels without sums run one thread per (sphere, box node);
# those that sum per sphere (links, refill, covering) one block per sphere, its threads striding
# over the box and their sums reduced in a fixed tree order; the drift's totals are summed per
# row, per plane, then over planes, in order. So a CUDA run is reproducible (no atomic sums),
# and differs from the CPU by the order of the sums only (round-off). The physics of a link, a
# lubricated pair, a contact, a collision, a refilled node and a node's momentum are the CPU's
# functions compiled as device functions. The only atomic is the integer minimum by which the
# lower sphere index claims a node inside two spheres.

_bounce_core_cuda = cuda.jit(device=True)(bounce_core.py_func)
_link_midpoint_cuda = cuda.jit(device=True, inline=True)(link_midpoint.py_func)
_wall_velocity_cuda = cuda.jit(device=True, inline=True)(wall_velocity.py_func)
_link_torque_cuda = cuda.jit(device=True, inline=True)(link_torque.py_func)
_refill_core_cuda = cuda.jit(device=True)(refill_core.py_func)
_momentum_core_cuda = cuda.jit(device=True)(momentum_core.py_func)
_post_slot_cuda = cuda.jit(device=True, inline=True)(post_slot.py_func)
_surface_velocity_cuda = cuda.jit(device=True)(surface_velocity_at.py_func)

_NO_CLAIM = 2**31 - 1


@cuda.jit(device=True, inline=True)
def _box_extent(m, nx, ny, nz):
    """Nodes per axis ``(sx, sy, sz)`` of the box of half-width ``m`` around a sphere (side
    ``2 m + 2``, at most the lattice's), as :func:`box_items` counts them."""
    side = 2 * m + 2
    return (side if side < nx else nx), (side if side < ny else ny), (side if side < nz else nz)


@cuda.jit(device=True, inline=True)
def _box_node(g, pos, m, nx, ny, nz):
    """Sphere ``p``, node ``(a, b, c)`` and offset ``(dx, dy, dz)`` from the centre of work item
    ``g`` (``p = -1`` past the last sphere)."""
    sx, sy, sz = _box_extent(m, nx, ny, nz)
    per = sx * sy * sz
    p = g // per
    if p >= pos.shape[0]:
        return -1, 0, 0, 0, 0.0, 0.0, 0.0
    a, b, c, dx, dy, dz = _box_coords(g - p * per, p, pos, m, nx, ny, nz, sy, sz)
    return p, a, b, c, dx, dy, dz


_wrap_cuda = cuda.jit(device=True, inline=True)(_wrap.py_func)


def box_items(n_particles: int, m: int, shape: tuple[int, int, int]) -> int:
    """Work items of the per-sphere box kernels: spheres x nodes of a box of half-width ``m``."""
    side = 2 * m + 2
    return n_particles * min(side, shape[0]) * min(side, shape[1]) * min(side, shape[2])


BOX_THREADS = 128
"""Threads of the block that handles one sphere's box in the kernels with per-sphere sums."""


@cuda.jit(device=True, inline=True)
def _box_coords(t, p, pos, m, nx, ny, nz, sy, sz):
    """Node ``(a, b, c)`` and offset ``(dx, dy, dz)`` of node ``t`` of sphere ``p``'s box."""
    ti = t // (sy * sz)
    tj = (t // sz) % sy
    tk = t % sz
    ix = int(math.floor(pos[p, 0])) - m + ti
    iy = int(math.floor(pos[p, 1])) - m + tj
    iz = int(math.floor(pos[p, 2])) - m + tk
    return (ix % nx, iy % ny, iz % nz, _wrap_cuda(ix - pos[p, 0], nx),
            _wrap_cuda(iy - pos[p, 1], ny), _wrap_cuda(iz - pos[p, 2], nz))


@cuda.jit(device=True, inline=True)
def _block_sum(buf, tid, nvals):
    """Sum ``buf[k, :]`` into ``buf[k, 0]`` for ``k < nvals`` (shared memory, a fixed tree
    order: the result does not depend on the scheduling of the threads)."""
    cuda.syncthreads()
    half = BOX_THREADS // 2
    while half > 0:
        if tid < half:
            for k in range(nvals):
                buf[k, tid] += buf[k, tid + half]
        cuda.syncthreads()
        half //= 2


@cuda.jit(device=True, inline=True)
def _block_sum3_into(buf, tid, x, y, z, out, p):
    """Sum each thread's ``(x, y, z)`` over the block (:func:`_block_sum`) into ``out[p]``."""
    buf[0, tid] = x
    buf[1, tid] = y
    buf[2, tid] = z
    _block_sum(buf, tid, 3)
    if tid == 0:
        out[p, 0] = buf[0, 0]
        out[p, 1] = buf[1, 0]
        out[p, 2] = buf[2, 0]


@cuda.jit
def sphere_links(f, owner, pos, vel, omg, m, shell2, galilean, pushed, force, torque):
    """Bounce-back along every link of sphere ``p = blockIdx`` and its force and torque.

    A link joins a fluid node (``owner == -1``) within ``sqrt(shell2)`` of the centre of sphere
    ``p`` to a neighbour ``x + c_q`` owned by ``p`` (the links of :func:`.bounce_back.build_links`),
    wall velocity ``u_b = V + Omega x r_b`` at the midpoint ``r_b = x + c_q/2 - X``. The
    threads of the block stride over the sphere's box; their sums are reduced in a fixed order
    and written to ``force[p]``, ``torque[p]``.
    """
    nx, ny, nz = owner.shape[0], owner.shape[1], owner.shape[2]
    p = cuda.blockIdx.x
    tid = cuda.threadIdx.x
    buf = cuda.shared.array((6, BOX_THREADS), float64)
    sx, sy, sz = _box_extent(m, nx, ny, nz)
    per = sx * sy * sz
    cx, cy, cz = pos[p, 0], pos[p, 1], pos[p, 2]
    vx, vy, vz = vel[p, 0], vel[p, 1], vel[p, 2]
    wx, wy, wz = omg[p, 0], omg[p, 1], omg[p, 2]
    sfx = 0.0
    sfy = 0.0
    sfz = 0.0
    stx = 0.0
    sty = 0.0
    stz = 0.0
    t = tid
    while t < per:
        a, b, c, dx, dy, dz = _box_coords(t, p, pos, m, nx, ny, nz, sy, sz)
        t += BOX_THREADS
        dxy = dx * dx + dy * dy
        if dxy + dz * dz >= shell2 or owner[a, b, c] != -1:
            continue
        for q in range(1, 19):
            i = a + _CX[q]
            i = i + nx if i < 0 else (i - nx if i >= nx else i)
            j = b + _CY[q]
            j = j + ny if j < 0 else (j - ny if j >= ny else j)
            k = c + _CZ[q]
            k = k + nz if k < 0 else (k - nz if k >= nz else k)
            if owner[i, j, k] != p:
                continue
            rx, ry, rz = _link_midpoint_cuda(a, b, c, q, cx, cy, cz, nx, ny, nz)
            ux, uy, uz = _wall_velocity_cuda(rx, ry, rz, vx, vy, vz, wx, wy, wz)
            fx, fy, fz = _bounce_core_cuda(f, a, b, c, q, ux, uy, uz, galilean, pushed)
            tx, ty, tz = _link_torque_cuda(rx, ry, rz, fx, fy, fz)
            sfx += fx
            sfy += fy
            sfz += fz
            stx += tx
            sty += ty
            stz += tz
    buf[0, tid] = sfx
    buf[1, tid] = sfy
    buf[2, tid] = sfz
    buf[3, tid] = stx
    buf[4, tid] = sty
    buf[5, tid] = stz
    _block_sum(buf, tid, 6)
    if tid == 0:
        force[p, 0] = buf[0, 0]
        force[p, 1] = buf[1, 0]
        force[p, 2] = buf[2, 0]
        torque[p, 0] = buf[3, 0]
        torque[p, 1] = buf[4, 0]
        torque[p, 2] = buf[5, 0]


@cuda.jit
def kick(vel, omg, force, torque, mass, inertia, with_torque):
    """``V += F/m`` (and ``Omega += T/I`` with ``with_torque``; else ``force`` is zeroed)."""
    i = cuda.grid(1)
    if i >= vel.shape[0]:
        return
    vel[i, 0] += force[i, 0] / mass
    vel[i, 1] += force[i, 1] / mass
    vel[i, 2] += force[i, 2] / mass
    if with_torque:
        omg[i, 0] += torque[i, 0] / inertia
        omg[i, 1] += torque[i, 1] / inertia
        omg[i, 2] += torque[i, 2] / inertia
    else:
        force[i, 0] = 0.0
        force[i, 1] = 0.0
        force[i, 2] = 0.0


@cuda.jit
def uncover(owner, solid, uncov, pos, m, r2):
    """Nodes of sphere ``p`` no longer inside it become fluid; ``uncov = p + 1`` marks them."""
    nx, ny, nz = owner.shape[0], owner.shape[1], owner.shape[2]
    p, a, b, c, dx, dy, dz = _box_node(cuda.grid(1), pos, m, nx, ny, nz)
    if p < 0 or owner[a, b, c] != p:
        return
    dxy = dx * dx + dy * dy
    if dxy + dz * dz >= r2:
        owner[a, b, c] = -1
        solid[a, b, c] = 0
        uncov[a, b, c] = p + 1


@cuda.jit
def claim(owner, claims, pos, m, r2):
    """Fluid nodes inside sphere ``p``: ``claims = min(claims, p)`` (the lower index wins)."""
    nx, ny, nz = owner.shape[0], owner.shape[1], owner.shape[2]
    p, a, b, c, dx, dy, dz = _box_node(cuda.grid(1), pos, m, nx, ny, nz)
    if p < 0 or owner[a, b, c] != -1:
        return
    dxy = dx * dx + dy * dy
    if dxy + dz * dz < r2:
        cuda.atomic.min(claims, (a, b, c), p)


@cuda.jit
def cover(owner, solid, claims, cov, pos, m):
    """Nodes claimed by sphere ``p`` become its solid nodes; ``cov = p + 1`` marks them."""
    nx, ny, nz = owner.shape[0], owner.shape[1], owner.shape[2]
    p, a, b, c, dx, dy, dz = _box_node(cuda.grid(1), pos, m, nx, ny, nz)
    if p < 0 or claims[a, b, c] != p:
        return
    owner[a, b, c] = p
    solid[a, b, c] = 1
    cov[a, b, c] = p + 1
    claims[a, b, c] = _NO_CLAIM


@cuda.jit
def mark_pending(solid, uncov, pos, m):
    """Uncovered nodes still fluid are pending (``solid = 2``): not a fluid neighbour yet."""
    nx, ny, nz = solid.shape[0], solid.shape[1], solid.shape[2]
    p, a, b, c, dx, dy, dz = _box_node(cuda.grid(1), pos, m, nx, ny, nz)
    if p >= 0 and uncov[a, b, c] == p + 1 and solid[a, b, c] == 0:
        solid[a, b, c] = 2


@cuda.jit
def refill_uncovered(f, solid, uncov, pos, vel, omg, m, pushed, given):
    """Refill the nodes uncovered by sphere ``p = blockIdx`` (:func:`.covering.refill`);
    ``given[p]`` is their momentum (fixed-order block sum), which the sphere gives."""
    nx, ny, nz = solid.shape[0], solid.shape[1], solid.shape[2]
    p = cuda.blockIdx.x
    tid = cuda.threadIdx.x
    buf = cuda.shared.array((6, BOX_THREADS), float64)
    sx, sy, sz = _box_extent(m, nx, ny, nz)
    per = sx * sy * sz
    sx_ = 0.0
    sy_ = 0.0
    sz_ = 0.0
    t = tid
    while t < per:
        a, b, c, dx, dy, dz = _box_coords(t, p, pos, m, nx, ny, nz, sy, sz)
        t += BOX_THREADS
        if uncov[a, b, c] != p + 1:
            continue
        ux, uy, uz = _surface_velocity_cuda(pos, vel, omg, p, a, b, c, nx, ny, nz)
        _refill_core_cuda(f, solid, a, b, c, ux, uy, uz, pushed)
        mx, my, mz = _momentum_core_cuda(f, a, b, c, pushed)
        sx_ += mx
        sy_ += my
        sz_ += mz
    _block_sum3_into(buf, tid, sx_, sy_, sz_, given, p)


@cuda.jit
def take_covered(f, solid, uncov, cov, pos, m, pushed, taken):
    """For sphere ``p = blockIdx``: its pending nodes become fluid, ``taken[p]`` is the momentum
    of the nodes it covered (after the refill, as on the CPU); the marks are cleared."""
    nx, ny, nz = solid.shape[0], solid.shape[1], solid.shape[2]
    p = cuda.blockIdx.x
    tid = cuda.threadIdx.x
    buf = cuda.shared.array((6, BOX_THREADS), float64)
    sx, sy, sz = _box_extent(m, nx, ny, nz)
    per = sx * sy * sz
    sx_ = 0.0
    sy_ = 0.0
    sz_ = 0.0
    t = tid
    while t < per:
        a, b, c, dx, dy, dz = _box_coords(t, p, pos, m, nx, ny, nz, sy, sz)
        t += BOX_THREADS
        if uncov[a, b, c] == p + 1:
            if solid[a, b, c] == 2:
                solid[a, b, c] = 0
            uncov[a, b, c] = 0
        if cov[a, b, c] == p + 1:
            mx, my, mz = _momentum_core_cuda(f, a, b, c, pushed)
            sx_ += mx
            sy_ += my
            sz_ += mz
            cov[a, b, c] = 0
    _block_sum3_into(buf, tid, sx_, sy_, sz_, taken, p)


@cuda.jit
def kick_impulse(vel, given, taken, mass):
    """``V += (taken - given)/m``: the momentum of refilled and covered nodes."""
    i = cuda.grid(1)
    if i < vel.shape[0]:
        vel[i, 0] += (taken[i, 0] - given[i, 0]) / mass
        vel[i, 1] += (taken[i, 1] - given[i, 1]) / mass
        vel[i, 2] += (taken[i, 2] - given[i, 2]) / mass


@cuda.jit
def fluid_row_totals(f, solid, pushed, rows):
    """``rows[r] = (mass, jx, jy, jz)`` of the fluid nodes of row ``r = x ny + y`` (``f`` in the
    layout ``pushed``; summed over ``z``, then ``q``, as on the CPU in either layout)."""
    nx, ny, nz = f.shape[1], f.shape[2], f.shape[3]
    r = cuda.grid(1)
    if r >= nx * ny:
        return
    x = r // ny
    y = r - x * ny
    mass = 0.0
    jx = 0.0
    jy = 0.0
    jz = 0.0
    for z in range(nz):
        if solid[x, y, z]:
            continue
        for q in range(19):
            s, i, j, k = _post_slot_cuda(q, x, y, z, nx, ny, nz, pushed)
            v = float64(f[s, i, j, k])
            mass += v
            jx += v * _CX[q]
            jy += v * _CY[q]
            jz += v * _CZ[q]
    rows[r, 0] = mass
    rows[r, 1] = jx
    rows[r, 2] = jy
    rows[r, 3] = jz


@cuda.jit
def plane_totals(rows, ny, planes):
    """``planes[x] = sum_y rows[x ny + y]`` in order of ``y``."""
    x = cuda.grid(1)
    if x >= planes.shape[0]:
        return
    for a in range(4):
        acc = 0.0
        for y in range(ny):
            acc += rows[x * ny + y, a]
        planes[x, a] = acc


@cuda.jit
def drift_amounts(planes, vel, n_p, mass, move_particles, step, removed, log, row, shift):
    """One thread: the drift removal's amounts, in a fixed order of summation.

    ``shift[0:3]`` is the fluid velocity shift ``-J/M`` (``J``, ``M`` summed over ``planes`` in
    order), ``shift[3:6]`` the mean sphere velocity (0 unless ``move_particles``); the removed
    momenta are added to ``removed`` and ``(step, |p|, |f|)`` logged in ``log[row]`` (see
    :meth:`..solver.Simulation.remove_drift`).
    """
    if cuda.grid(1) != 0:
        return
    tot0 = 0.0
    tot1 = 0.0
    tot2 = 0.0
    tot3 = 0.0
    for x in range(planes.shape[0]):
        tot0 += planes[x, 0]
        tot1 += planes[x, 1]
        tot2 += planes[x, 2]
        tot3 += planes[x, 3]
    pp = 0.0
    ff = 0.0
    for a in range(3):
        mean_v = 0.0
        if move_particles and n_p > 0:
            acc = 0.0
            for i in range(n_p):
                acc += vel[i, a]
            mean_v = acc / n_p
        shift[3 + a] = mean_v
        rp = mass * n_p * mean_v
        rf = tot1 if a == 0 else (tot2 if a == 1 else tot3)
        shift[a] = -rf / tot0 if tot0 > 0.0 else 0.0
        removed[a] += rp + rf
        pp += rp * rp
        ff += rf * rf
    log[row, 0] = step
    log[row, 1] = math.sqrt(pp)
    log[row, 2] = math.sqrt(ff)


@cuda.jit
def remove_mean_velocity(vel, shift):
    i = cuda.grid(1)
    if i < vel.shape[0]:
        vel[i, 0] -= shift[3]
        vel[i, 1] -= shift[4]
        vel[i, 2] -= shift[5]


@cuda.jit
def shift_velocity_dev(f, solid, shift, pushed):
    """:func:`shift_velocity` with ``du = shift[0:3]`` read on the device."""
    nx, ny, nz = f.shape[1], f.shape[2], f.shape[3]
    i = cuda.grid(1)
    if i >= nx * ny * nz:
        return
    x, y, z = _unflatten(i, ny, nz)
    if solid[x, y, z]:
        return
    _shift_node(f, x, y, z, shift[0], shift[1], shift[2], pushed)


DRIFT_LOG_ROWS = 256
"""Drift removals logged on the device between two reads of the log by the host."""


class DeviceParticles:
    """Spheres, the owner map and the solid mask of a :class:`..solver.Simulation` on the GPU.

    One :meth:`advance` is the CPU's ``Simulation._advance`` (links and bounce-back, stream and
    collide, forces with lubrication, collisions, solid-map update with refill and covering)
    as kernel launches on device arrays, with no copy between host and device; so is
    :meth:`remove_drift`. The host reads the state (:meth:`get`) only when asked, at outputs
    and checkpoints.
    """

    def __init__(self, sim) -> None:
        self.shape = sim.shape
        n_p = sim.n_particles
        self.n_p = n_p
        self.arrays = {
            "positions": cuda.to_device(np.ascontiguousarray(sim._positions, np.float64)),
            "velocities": cuda.to_device(np.ascontiguousarray(sim._velocities, np.float64)),
            "omegas": cuda.to_device(np.ascontiguousarray(sim._omegas, np.float64)),
            "particle_force": cuda.to_device(
                np.ascontiguousarray(sim._particle_force, np.float64)),
            "hydro_force": cuda.to_device(np.zeros((n_p, 3))),
            "hydro_torque": cuda.to_device(np.zeros((n_p, 3))),
            "owner": cuda.to_device(np.ascontiguousarray(sim._owner, np.int32)),
            "solid_host": cuda.to_device(np.ascontiguousarray(sim._solid_host, np.uint8)),
            "removed_momentum": cuda.to_device(np.zeros(3)),
        }
        self.total = cuda.to_device(np.zeros((max(n_p, 1), 3)))
        self.given = cuda.to_device(np.zeros((max(n_p, 1), 3)))
        self.taken = cuda.to_device(np.zeros((max(n_p, 1), 3)))
        self.counters = cuda.to_device(np.zeros(3, np.int64))  # collisions, collapse, pairs
        self.cells = DeviceCells(n_p, tuple(float(v) for v in sim.box), 2.0 * sim.contact_radius)
        nx, ny, _ = self.shape
        self.rows = cuda.to_device(np.zeros((nx * ny, 4)))
        self.planes = cuda.to_device(np.zeros((nx, 4)))
        self.shift = cuda.to_device(np.zeros(6))
        self.log = cuda.to_device(np.zeros((DRIFT_LOG_ROWS, 3)))
        self.log_rows = 0
        self.log_host: list[tuple[int, float, float]] = []
        marks = np.zeros(self.shape, np.int32)
        self.uncov = cuda.to_device(marks)
        self.cov = cuda.to_device(marks)
        self.claims = cuda.to_device(np.full(self.shape, _NO_CLAIM, np.int32))

    @property
    def solid(self):
        return self.arrays["solid_host"]

    # --- host access (outputs, checkpoints) -------------------------------------------------
    def get(self, name: str) -> Any:
        """A host copy of ``name`` (an array, ``n_collisions`` or ``drift_log``)."""
        if name == "n_collisions":
            counters = self.counters.copy_to_host()
            if counters[1]:
                raise RuntimeError("too many collisions in one time step (inelastic collapse)")
            return int(counters[0])
        if name == "drift_log":
            rows = self.log.copy_to_host()[: self.log_rows]
            return self.log_host + [(int(s), float(p), float(g)) for s, p, g in rows]
        return self.arrays[name].copy_to_host()

    def put(self, name: str, value: Any) -> None:
        """Upload ``value`` as ``name`` (at set-up and on resume)."""
        if name == "n_collisions":
            self.counters = cuda.to_device(np.array([int(value), 0, 0], np.int64))
        elif name == "drift_log":
            self.log_host = [(int(s), float(p), float(g)) for s, p, g in value]
            self.log_rows = 0
        else:
            old = self.arrays[name]
            self.arrays[name] = cuda.to_device(np.ascontiguousarray(value, old.dtype))

    # --- one step --------------------------------------------------------------------------
    def links(self, sim) -> None:
        """Bounce-back along every link; the hydrodynamic force and torque of each sphere."""
        arr = self.arrays
        m, shell2, _, _ = _link_box(sim.radius, self.shape)
        sphere_links[self.n_p, BOX_THREADS](sim.f, arr["owner"], arr["positions"],
                                            arr["velocities"], arr["omegas"], m, shell2,
                                            sim.galilean, bool(sim.pushed),
                                            arr["hydro_force"], arr["hydro_torque"])

    def move(self, sim) -> None:
        """Forces, collisions and the solid map after the fluid step (the particle half)."""
        arr = self.arrays
        pos, vel, omg = arr["positions"], arr["velocities"], arr["omegas"]
        grid = blocks(self.n_p)
        bx, by, bz = (float(v) for v in sim.box)
        sigma = 2.0 * sim.contact_radius
        lub = sim.lub_cutoff > 0.0
        lub_range = lubrication_reach(sigma, sim.lub_cutoff) if lub else 0.0
        cells = self.cells
        cells.build(pos, vel, sigma, 1.0, lub_range)
        total_forces[grid, THREADS](pos, vel, arr["hydro_force"], arr["particle_force"],
                                    self.total, sim.contact_radius, sim.nu, sim.lub_cutoff,
                                    sim.lub_epsilon, bx, by, bz, lub, lub_range,
                                    *cells.lists())
        kick[grid, THREADS](vel, omg, self.total, arr["hydro_torque"], sim.mass, sim.inertia,
                            True)
        collisions[1, COLLISION_THREADS](pos, vel, 1.0, sigma * sigma, sim.restitution, bx, by,
                                         bz, MAX_EVENTS_PER_PARTICLE * max(self.n_p, 1),
                                         self.counters, cells.grid, cells.geom, cells.cell_of,
                                         cells.starts, cells.members)
        m = int(math.ceil(sim.radius)) + 2
        r2 = sim.radius * sim.radius
        items = blocks(box_items(self.n_p, m, self.shape))
        owner, solid = arr["owner"], arr["solid_host"]
        uncover[items, THREADS](owner, solid, self.uncov, pos, m, r2)
        claim[items, THREADS](owner, self.claims, pos, m, r2)
        cover[items, THREADS](owner, solid, self.claims, self.cov, pos, m)
        mark_pending[items, THREADS](solid, self.uncov, pos, m)
        pushed = bool(sim.pushed)
        refill_uncovered[self.n_p, BOX_THREADS](sim.f, solid, self.uncov, pos, vel, omg, m,
                                                pushed, self.given)
        take_covered[self.n_p, BOX_THREADS](sim.f, solid, self.uncov, self.cov, pos, m,
                                            pushed, self.taken)
        kick_impulse[grid, THREADS](vel, self.given, self.taken, sim.mass)

    def remove_drift(self, sim) -> None:
        """The drift removal of :meth:`..solver.Simulation.remove_drift` on the device."""
        if self.log_rows == DRIFT_LOG_ROWS:  # the log is full: the host takes it
            self.log_host = self.get("drift_log")
            self.log_rows = 0
        arr = self.arrays
        nx, ny, nz = self.shape
        fluid_row_totals[blocks(nx * ny), THREADS](sim.f, arr["solid_host"], bool(sim.pushed),
                                                   self.rows)
        plane_totals[blocks(nx), THREADS](self.rows, ny, self.planes)
        move = self.n_p > 0 and not sim.fixed
        drift_amounts[1, 1](self.planes, arr["velocities"], self.n_p, sim.mass, move,
                            float(sim.step_count), arr["removed_momentum"], self.log,
                            self.log_rows, self.shift)
        self.log_rows += 1
        if move:
            remove_mean_velocity[blocks(self.n_p), THREADS](arr["velocities"], self.shift)
        shift_velocity_dev[blocks(nx * ny * nz), THREADS](sim.f, arr["solid_host"], self.shift,
                                                          bool(sim.pushed))
