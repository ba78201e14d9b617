"""The coupled step's fluid sweep on the CPU: bounce-back on the spheres inside the sweep.

Lattice units throughout (node spacing 1, time step 1, fluid reference density 1; forces are
momentum per step). The physics of a link is that of :mod:`.bounce_back` (Ladd's moving-wall
bounce-back ``f_qbar(x, t+1) = f*_q(x, t) - 6 w_q (c_q . u_b)``, ``u_b = V + Omega x r_b`` at
the link midpoint, and the momentum exchange with the correction of Wen et al. 2014), one
definition: :func:`.bounce_back.bounce_core`. What differs from a link list built for the whole
box (:func:`.bounce_back.build_links`) and bounced back in a pass of its own
(:func:`.bounce_back.sphere_forces`) is when and where the links are handled:

- each x plane, right before the sweep streams and collides it, finds its links from the solid
  map (bit ``q`` of a fluid node's link mask set when ``x + c_q`` is solid; the sphere from the
  owner map) and bounces them back; no link list is built or stored (the aim was also to have
  the populations in the cache for the plane's sweep: measured, the links cost about what they
  cost in a pass of their own, docs/dns.md);
- the plane is then streamed and collided by the masked kernel of :mod:`.kernels_cpu`.

Populations after the step are bit for bit those of the two-pass scheme: the ghost place a link
writes is read by its own fluid node only, and the ``f*_q(x)`` it reads is written by no node in
the step (:mod:`.layout`), so writing the ghost just before the plane's sweep instead of before
the whole sweep changes no value. The force and torque on each sphere are summed per x plane
into ``acc[p, t]`` (``t`` the plane's place in the sphere's box, :func:`box_span`) and then over
the planes in order: the same link forces summed in another order (a difference of round-off
against :func:`.bounce_back.sphere_forces`), independent of the number of threads.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from llvmlite import ir
from numba import prange
from numba.core import cgutils, types
from numba.extending import intrinsic

from hcsflow.backends.dns.bounce_back import bounce_core, link_midpoint, link_torque, wall_velocity
from hcsflow.backends.dns.kernels_cpu import (
    _check_populations,
    _local_forced,
    _local_masked,
    _neighbour_planes,
    _own_planes,
    _push_forced,
    _push_masked,
)
from hcsflow.backends.dns.lattice import VELOCITIES
from hcsflow.backends.dns.solid_map import _step_index


def box_span(radius: float) -> tuple[int, int]:
    """``(margin, span)`` for the per-plane sums of a sphere of input ``radius`` (lattice units).

    A fluid node with a link into a sphere centred at ``X`` lies in an x plane with
    ``floor(X_x) - ceil(a) - 1 <= x <= floor(X_x) + ceil(a) + 1`` (solid nodes are within ``a``
    of the centre, a link is one node long), so ``t = (x - floor(X_x) + margin) mod nx`` with
    ``margin = ceil(a) + 1`` is in ``[0, span)`` and differs between planes.
    """
    margin = int(math.ceil(radius)) + 1
    return margin, 2 * margin + 2


@intrinsic
def _lowest_bit(typingctx, m):
    """The index of the lowest set bit of the uint64 ``m`` (``m != 0``; LLVM's ``cttz``): a
    link mask's directions one after the other, without a branch per direction (measured a few
    ms a step faster than testing each of the 18 bits, docs/dns.md)."""
    if m != types.uint64:
        return None

    def codegen(context, builder, sig, args):
        i64 = ir.IntType(64)
        fnty = ir.FunctionType(i64, [i64, ir.IntType(1)])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.cttz.i64")
        return builder.call(fn, [args[0], ir.Constant(ir.IntType(1), 1)])

    return types.uint64(types.uint64), codegen


@numba.njit(cache=True)
def _row_masks(solid, x, y, masks):
    """``masks[z]``: bit ``q`` set when the fluid node ``(x, y, z)`` has a solid neighbour
    ``x + c_q`` (0 for solid nodes). One loop over z per direction (vectorised)."""
    nx, ny, nz = solid.shape
    for z in range(nz):
        masks[z] = 0
    for q in range(1, 19):
        row = solid[_step_index(x + VELOCITIES[q, 0], nx), _step_index(y + VELOCITIES[q, 1], ny)]
        bit = np.uint32(1 << q)
        dz = VELOCITIES[q, 2]
        if dz == 0:
            for z in range(nz):
                masks[z] |= bit * np.uint32(row[z] != 0)
        elif dz == 1:
            for z in range(nz - 1):
                masks[z] |= bit * np.uint32(row[z + 1] != 0)
            masks[nz - 1] |= bit * np.uint32(row[0] != 0)
        else:
            for z in range(1, nz):
                masks[z] |= bit * np.uint32(row[z - 1] != 0)
            masks[0] |= bit * np.uint32(row[nz - 1] != 0)
    own = solid[x, y]
    for z in range(nz):
        masks[z] *= np.uint32(own[z] == 0)


@numba.njit(cache=True)
def _bounce_plane(f, solid, owner, x, positions, velocities, omegas, galilean, pushed, margin,
                  acc, masks):
    """Bounce back every link of the fluid nodes of plane ``x`` (:func:`.bounce_back.bounce_core`)
    and add each link's force and torque to ``acc[p, t]``."""
    nx, ny, nz = solid.shape
    for y in range(ny):
        _row_masks(solid, x, y, masks)
        for z in range(nz):
            mask = np.uint64(masks[z])
            while mask != 0:
                q = np.int64(_lowest_bit(mask))
                mask &= mask - np.uint64(1)
                p = owner[_step_index(x + VELOCITIES[q, 0], nx),
                          _step_index(y + VELOCITIES[q, 1], ny),
                          _step_index(z + VELOCITIES[q, 2], nz)]
                cx, cy, cz = positions[p, 0], positions[p, 1], positions[p, 2]
                rx, ry, rz = link_midpoint(x, y, z, q, cx, cy, cz, nx, ny, nz)
                ux, uy, uz = wall_velocity(rx, ry, rz, velocities[p, 0], velocities[p, 1],
                                           velocities[p, 2], omegas[p, 0], omegas[p, 1],
                                           omegas[p, 2])
                fx, fy, fz = bounce_core(f, x, y, z, q, ux, uy, uz, galilean, pushed)
                tx, ty, tz = link_torque(rx, ry, rz, fx, fy, fz)
                t = x - int(math.floor(cx)) + margin  # in (-nx, 2 nx): one wrap, no division
                t += nx * (t < 0) - nx * (t >= nx)
                acc[p, t, 0] += fx
                acc[p, t, 1] += fy
                acc[p, t, 2] += fz
                acc[p, t, 3] += tx
                acc[p, t, 4] += ty
                acc[p, t, 5] += tz


@numba.njit(parallel=True, cache=True)
def _sweep(f, rows, lam_e, lam_o, gx, gy, gz, forced, solid, owner, positions, velocities,
           omegas, galilean, pushed, margin, acc):
    nx = rows.shape[1]
    for x in prange(nx):
        masks = np.empty(solid.shape[2], np.uint32)
        # the links first (a call of its own: the plane functions' arguments are noalias)
        _bounce_plane(f, solid, owner, np.int64(x), positions, velocities, omegas, galilean,
                      pushed, margin, acc, masks)
        if pushed:
            p = _own_planes(rows, x)
            if forced:
                _local_forced(p, solid[x], lam_e, lam_o, gx, gy, gz)
            else:
                _local_masked(p, solid[x], lam_e, lam_o, gx, gy, gz)
        else:
            s = _neighbour_planes(rows, x, nx)
            if forced:
                _push_forced(s, solid[x], lam_e, lam_o, gx, gy, gz)
            else:
                _push_masked(s, solid[x], lam_e, lam_o, gx, gy, gz)


@numba.njit(parallel=True, cache=True)
def _reduce(acc, force, torque):
    """``force[p] = sum_t acc[p, t, :3]``, ``torque[p] = sum_t acc[p, t, 3:]`` in plane order;
    ``acc`` zeroed for the next step."""
    for p in prange(acc.shape[0]):
        for a in range(3):
            sf = 0.0
            st = 0.0
            for t in range(acc.shape[1]):
                sf += acc[p, t, a]
                st += acc[p, t, 3 + a]
                acc[p, t, a] = 0.0
                acc[p, t, 3 + a] = 0.0
            force[p, a] = sf
            torque[p, a] = st


def sphere_sums(n_particles: int, radius: float) -> np.ndarray:
    """A zeroed ``acc`` for :func:`coupled_stream_collide`: ``(N, span, 6)`` float64."""
    return np.zeros((n_particles, box_span(radius)[1], 6))


def coupled_stream_collide(f, lam_e: float, lam_o: float, pushed: bool, solid, owner,
                           positions, velocities, omegas, galilean: float, radius: float,
                           acc: np.ndarray, force: tuple[float, float, float] | None = None,
                           ) -> tuple[np.ndarray, np.ndarray]:
    """Bounce-back on every link, then stream and collide the fluid nodes: one step of ``f``.

    ``f`` holds post-collision populations in the layout ``pushed`` (:mod:`.layout`), made by
    :func:`.kernels_cpu.padded_like`; ``solid`` (uint8) and ``owner`` (int32, -1 fluid) the
    solid map of spheres of input ``radius`` at ``positions`` with ``velocities`` and
    ``omegas`` (N, 3); ``galilean`` 1 or 0 (Wen et al.'s correction); ``force`` an optional
    uniform body force density on the fluid (Guo). ``acc`` is the zeroed work array of
    :func:`sphere_sums`, returned zeroed. Returns the hydrodynamic force and torque on each
    sphere, (N, 3) each (momentum per step). The same populations, bit for bit, as
    :func:`.bounce_back.sphere_forces` followed by :func:`.kernels_cpu.stream_collide` with the
    solid mask; the same forces up to the order of the sums.
    """
    rows, margin = checked_sweep_arguments(f, {"solid": solid, "owner": owner},
                                           positions.shape[0], radius, acc)
    g = (0.0, 0.0, 0.0) if force is None else tuple(float(v) for v in force)
    _sweep(f, rows, float(lam_e), float(lam_o), g[0], g[1], g[2], force is not None,
           np.ascontiguousarray(solid), owner, positions, velocities, omegas, float(galilean),
           bool(pushed), margin, acc)
    return sphere_totals(acc)


def checked_sweep_arguments(f, maps: dict[str, np.ndarray], n_particles: int, radius: float,
                            acc: np.ndarray) -> tuple[np.ndarray, int]:
    """The checks a sweep with per-sphere sums makes of its arguments (ValueError naming the
    one that does not fit): ``f`` a padded population array, each of ``maps`` (name -> array)
    of the nodes' shape, ``acc`` of :func:`sphere_sums` and the sphere's box within the box.
    Returns the rows with halos of ``f`` and the sums' ``margin`` (:func:`box_span`)."""
    rows = _check_populations(f)
    if any(m.shape != f.shape[1:] for m in maps.values()):
        named = " and ".join(f"{name} {m.shape}" for name, m in maps.items())
        raise ValueError(f"{named} must have the shape {f.shape[1:]} of the nodes")
    margin, span = box_span(radius)
    if acc.shape != (n_particles, span, 6):
        raise ValueError(f"acc {acc.shape} must be sphere_sums({n_particles}, {radius}): "
                         f"{(n_particles, span, 6)}")
    if margin >= f.shape[1]:
        raise ValueError(f"radius = {radius} is too large for a box of {f.shape[1]} nodes")
    return rows, margin


def sphere_totals(acc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The force and torque on each sphere, (N, 3) each, from the per-plane sums ``acc``
    (:func:`_reduce`, which zeroes ``acc`` for the next step)."""
    out_f = np.empty((acc.shape[0], 3))
    out_t = np.empty((acc.shape[0], 3))
    _reduce(acc, out_f, out_t)
    return out_f, out_t
