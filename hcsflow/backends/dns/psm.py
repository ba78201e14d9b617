"""The partially saturated method (PSM) of Noble & Torczynski (1998): spheres as a solid
fraction of each node, the fluid step blended with a solid collision, no links.

Lattice units throughout (node spacing 1, time step 1, fluid reference density 1; forces are
momentum per step). Every node holds fluid; a node covered by a sphere to a fraction
``eps`` (:func:`solid_fraction`) collides as

    f_q(x, t+1) = f_q + (1 - B) Omega^TRT_q + B Omega^s_q,
    Omega^s_q = [f_qbar - f^eq_qbar(rho, u)] - [f_q - f^eq_q(rho, u_s)],

with the pulled populations ``f_q``, the node's ``rho`` and ``u`` (Guo's half force included
when a body force acts) and the velocity ``u_s = V + Omega x r`` of the covering sphere at the
node (Noble & Torczynski 1998, Int. J. Mod. Phys. C 9, 1189; the TRT collision of
:mod:`.kernels_cpu` in place of their BGK). The weight ``B`` is the solid fraction itself by
default (``weighting="fraction"``) or their ``B = eps (tau_+ - 1/2)/((1 - eps) + (tau_+ - 1/2))``
(``"noble_torczynski"``, :func:`b_weight`); measured against Zick & Homsy's drag at 10 nodes
per d, ``B = eps`` is within 2% and theirs 10-17% low (docs/dns.md). Guo's body-force source
is part of ``Omega^TRT`` and so acts on the fluid share ``1 - B``. The hydrodynamic force on
the sphere is what the solid collision takes from the fluid, ``F = -sum_x B sum_q Omega^s_q
c_q``, and the torque ``sum_x r x F_x`` about its centre (``r`` the node relative to the
centre, minimum image): fluid plus sphere momentum is conserved to round-off.

The solid fraction of a node at distance ``r`` from a sphere's centre is the linear
estimate ``eps = clip(a + 1/2 - r, 0, 1)`` (exact for a plane surface normal to a lattice
axis); where two spheres reach one node, the larger fraction and its sphere are kept (only
within a node of contact). This module is the CPU path; the step streams in place like the
fluid kernels (:mod:`.layout`, the AA pattern) and shares their collision
(:func:`.kernels_cpu.collide`): per row, the nodes before and after the covered range take
the plain kernel, the range the blended one, both vectorised.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import prange

from hcsflow.backends.dns.bounce_back import _wrap
from hcsflow.backends.dns.coupled_sweep import checked_sweep_arguments, sphere_totals
from hcsflow.backends.dns.kernels_cpu import (
    W0,
    W1,
    W2,
    _fill_halos,
    _flush_halos,
    _neighbour_planes,
    _NoAliasCompiler,
    _own_planes,
    _plane_node,
    collide,
)


def b_weight(eps: np.ndarray | float, tau_plus: float) -> np.ndarray | float:
    """Noble & Torczynski's weight ``B = eps (tau - 1/2)/((1 - eps) + (tau - 1/2))`` of the
    solid collision for a solid fraction ``eps`` in [0, 1] (``tau = tau_+``)."""
    t = tau_plus - 0.5
    return eps * t / ((1.0 - eps) + t)


@numba.njit(parallel=True, cache=True)
def _fraction(positions, radius, tau_plus, nt, b, owner, eps):
    nx, ny, nz = b.shape
    reach = int(math.ceil(radius + 0.5))
    t = tau_plus - 0.5
    for x in prange(nx):
        for y in range(ny):
            for z in range(nz):
                b[x, y, z] = 0.0
                eps[x, y, z] = 0.0
                owner[x, y, z] = -1
        for p in range(positions.shape[0]):
            dx = _wrap(x - positions[p, 0], nx)
            if abs(dx) > radius + 0.5:
                continue
            cy = positions[p, 1]
            cz = positions[p, 2]
            for j in range(int(math.floor(cy)) - reach, int(math.floor(cy)) + reach + 2):
                dy = j - cy
                yy = j % ny
                for k in range(int(math.floor(cz)) - reach, int(math.floor(cz)) + reach + 2):
                    dz = k - cz
                    r = math.sqrt(dx * dx + dy * dy + dz * dz)
                    e = radius + 0.5 - r
                    if e <= 0.0:
                        continue
                    if e > 1.0:
                        e = 1.0
                    zz = k % nz
                    if e > eps[x, yy, zz]:
                        eps[x, yy, zz] = e
                        owner[x, yy, zz] = p
                        b[x, yy, zz] = e * t / ((1.0 - e) + t) if nt else e


WEIGHTINGS = ("fraction", "noble_torczynski")
"""The weights ``B(eps)`` of the solid collision: ``B = eps``, or :func:`b_weight`."""


def solid_fraction(positions: np.ndarray, radius: float, tau_plus: float, b: np.ndarray,
                   owner: np.ndarray, eps: np.ndarray | None = None,
                   weighting: str = "fraction") -> None:
    """Fill ``b`` (float64, the weight ``B`` of every node), ``owner`` (int32, the covering
    sphere or -1) and, if given, ``eps`` (the solid fraction) for spheres of ``radius`` at
    ``positions`` (N, 3) in the periodic box of ``b.shape`` nodes (module doc); ``weighting``
    one of :data:`WEIGHTINGS`."""
    if weighting not in WEIGHTINGS:
        raise ValueError(f"weighting = {weighting!r} must be one of {list(WEIGHTINGS)}")
    if eps is None:
        eps = np.empty_like(b)
    if b.shape != owner.shape or b.shape != eps.shape:
        raise ValueError(f"b {b.shape}, owner {owner.shape} and eps {eps.shape} must agree")
    _fraction(np.ascontiguousarray(positions, dtype=np.float64), float(radius),
              float(tau_plus), weighting == "noble_torczynski", b, owner, eps)


@numba.njit(inline="always", cache=True)
def _psm_pair(s, d, nq, nb, cu, cs, bb, wr, even):
    """The solid collision of the pair ``(q, qbar)`` blended into its TRT result ``(nq, nb)``.

    ``s = f_q + f_qbar``, ``d = f_q - f_qbar`` (pulled), ``cu = c_q.u``, ``cs = c_q.u_s``,
    ``wr = w_q rho``, ``even = (1 - 3/2 u_s^2) - (1 - 3/2 u^2)``. With
    ``E = wr (even + 9/2 (cs^2 - cu^2))`` and ``O = 3 wr (cs + cu)``:
    ``Omega^s_q = E + O - d``, ``Omega^s_qbar = E - O + d``; each new value is
    ``n + B (Omega^s - n + f)``. Returns the two and ``2 B (d - O)``, the pair's share of the
    force on the solid along ``c_q``.
    """
    e = wr * (even + 4.5 * (cs * cs - cu * cu))
    o = 3.0 * wr * (cs + cu)
    fq = 0.5 * (s + d)
    fb = 0.5 * (s - d)
    return (nq + bb * ((e + o - d) - nq + fq), nb + bb * ((e - o + d) - nb + fb),
            2.0 * bb * (d - o))


@numba.njit(inline="always", cache=True, error_model="numpy")
def blend_solid(f0, f1, f2, f3, f4, f5, f6, f7, f8, f9, f10, f11, f12, f13, f14, f15, f16,
                f17, f18, n, gx, gy, gz, forced, bb, sx, sy, sz):
    """The TRT result ``n`` (19 new populations, :func:`.kernels_cpu.collide` of the pulled
    ``f0 .. f18``) blended with the solid collision (module doc) at weight ``bb`` and solid
    velocity ``(sx, sy, sz)``: the 19 new populations and the force on the solid
    ``(Fx, Fy, Fz)``, a tuple of 22. With ``bb = 0`` the populations are ``n`` and the force
    is zero."""
    s1 = f1 + f2
    d1 = f1 - f2
    s3 = f3 + f4
    d3 = f3 - f4
    s5 = f5 + f6
    d5 = f5 - f6
    s7 = f7 + f8
    d7 = f7 - f8
    s9 = f9 + f10
    d9 = f9 - f10
    s11 = f11 + f12
    d11 = f11 - f12
    s13 = f13 + f14
    d13 = f13 - f14
    s15 = f15 + f16
    d15 = f15 - f16
    s17 = f17 + f18
    d17 = f17 - f18
    rho = (f0 + ((s1 + s3) + (s5 + s7))) + ((s9 + s11) + (s13 + (s15 + s17)))
    jx = (d1 + d7) + (d9 + (d11 + d13))
    jy = (d3 + d7) + ((d15 + d17) - d9)
    jz = (d5 + d11) + ((d15 - d17) - d13)
    if forced:
        jx = jx + 0.5 * gx
        jy = jy + 0.5 * gy
        jz = jz + 0.5 * gz
    inv_rho = 1.0 / rho
    ux = jx * inv_rho
    uy = jy * inv_rho
    uz = jz * inv_rho
    even = 1.5 * (((ux * ux + uy * uy) + uz * uz) - ((sx * sx + sy * sy) + sz * sz))
    w1 = W1 * rho
    w2 = W2 * rho
    n0 = n[0] + bb * (W0 * rho * even)
    n1, n2, a1 = _psm_pair(s1, d1, n[1], n[2], ux, sx, bb, w1, even)
    n3, n4, a3 = _psm_pair(s3, d3, n[3], n[4], uy, sy, bb, w1, even)
    n5, n6, a5 = _psm_pair(s5, d5, n[5], n[6], uz, sz, bb, w1, even)
    n7, n8, a7 = _psm_pair(s7, d7, n[7], n[8], ux + uy, sx + sy, bb, w2, even)
    n9, n10, a9 = _psm_pair(s9, d9, n[9], n[10], ux - uy, sx - sy, bb, w2, even)
    n11, n12, a11 = _psm_pair(s11, d11, n[11], n[12], ux + uz, sx + sz, bb, w2, even)
    n13, n14, a13 = _psm_pair(s13, d13, n[13], n[14], ux - uz, sx - sz, bb, w2, even)
    n15, n16, a15 = _psm_pair(s15, d15, n[15], n[16], uy + uz, sy + sz, bb, w2, even)
    n17, n18, a17 = _psm_pair(s17, d17, n[17], n[18], uy - uz, sy - sz, bb, w2, even)
    fx = (a1 + a7) + (a9 + (a11 + a13))
    fy = (a3 + a7) + ((a15 + a17) - a9)
    fz = (a5 + a11) + ((a15 - a17) - a13)
    return (n0, n1, n2, n3, n4, n5, n6, n7, n8, n9, n10, n11, n12, n13, n14, n15, n16, n17, n18,
            fx, fy, fz)


@numba.njit(inline="always", cache=True, error_model="numpy")
def _psm_node(s, y, ym, yp, zz, zm, zp, lam_e, lam_o, gx, gy, gz, se, so, forced, bb, sx, sy,
              sz, ox, oy, oz, z):
    """:func:`.kernels_cpu._plane_node` with :func:`blend_solid`; the node's force on the
    solid into ``out[0:3, z]``."""
    f0 = s[0][y, zz]
    f1 = s[1][y, zz]
    f2 = s[2][y, zz]
    f3 = s[3][ym, zz]
    f4 = s[4][yp, zz]
    f5 = s[5][y, zm]
    f6 = s[6][y, zp]
    f7 = s[7][ym, zz]
    f8 = s[8][yp, zz]
    f9 = s[9][yp, zz]
    f10 = s[10][ym, zz]
    f11 = s[11][y, zm]
    f12 = s[12][y, zp]
    f13 = s[13][y, zp]
    f14 = s[14][y, zm]
    f15 = s[15][ym, zm]
    f16 = s[16][yp, zp]
    f17 = s[17][ym, zp]
    f18 = s[18][yp, zm]
    c = collide(f0, f1, f2, f3, f4, f5, f6, f7, f8, f9, f10, f11, f12, f13, f14, f15, f16, f17,
                f18, lam_e, lam_o, gx, gy, gz, se, so, forced)
    n = blend_solid(f0, f1, f2, f3, f4, f5, f6, f7, f8, f9, f10, f11, f12, f13, f14, f15, f16,
                    f17, f18, c, gx, gy, gz, forced, bb, sx, sy, sz)
    s[0][y, zz] = n[0]
    s[2][y, zz] = n[1]
    s[1][y, zz] = n[2]
    s[4][yp, zz] = n[3]
    s[3][ym, zz] = n[4]
    s[6][y, zp] = n[5]
    s[5][y, zm] = n[6]
    s[8][yp, zz] = n[7]
    s[7][ym, zz] = n[8]
    s[10][ym, zz] = n[9]
    s[9][yp, zz] = n[10]
    s[12][y, zp] = n[11]
    s[11][y, zm] = n[12]
    s[14][y, zm] = n[13]
    s[13][y, zp] = n[14]
    s[16][yp, zp] = n[15]
    s[15][ym, zm] = n[16]
    s[18][yp, zm] = n[17]
    s[17][ym, zp] = n[18]
    ox[z] = n[19]
    oy[z] = n[20]
    oz[z] = n[21]


@numba.njit(inline="always", cache=True, error_model="numpy")
def _psm_row_body(s, y, ym, yp, lo, hi, lam_e, lam_o, gx, gy, gz, bp, sx, sy, sz, ox, oy, oz,
                  local, forced):
    """Nodes ``lo <= z < hi`` of row ``y`` with the solid collision (``local``: from the
    pushed layout, every neighbour the node itself): ``bp`` the row's weights, ``us`` (3, nz)
    its solid velocities, ``out`` (3, nz) the forces on the solid. ``local`` and ``forced``
    are constants of each compiled variant, so that the z loop is vectorised."""
    se = 1.0 - 0.5 * lam_e
    so = 1.0 - 0.5 * lam_o
    # unsigned node indices from a loop that starts at 0: no index can wrap, so the loop is
    # vectorised (with a signed start it was not: measured, docs/dns.md)
    base = np.uint64(lo)
    one = np.uint64(1)
    two = np.uint64(2)
    for i in range(hi - lo):
        z = base + np.uint64(i)
        if local:
            _psm_node(s, y, y, y, z + one, z + one, z + one, lam_e, lam_o, gx, gy, gz, se, so,
                      forced, bp[z], sx[z], sy[z], sz[z], ox, oy, oz, z)
        else:
            _psm_node(s, y, ym, yp, z + one, z, z + two, lam_e, lam_o, gx, gy, gz, se, so,
                      forced, bp[z], sx[z], sy[z], sz[z], ox, oy, oz, z)


@numba.njit(inline="always", cache=True, error_model="numpy")
def _fluid_row_body(s, y, ym, yp, lo, hi, lam_e, lam_o, gx, gy, gz, local, forced):
    """Nodes ``lo <= z < hi`` of row ``y`` with the plain TRT collision (no solid there)."""
    se = 1.0 - 0.5 * lam_e
    so = 1.0 - 0.5 * lam_o
    base = np.uint64(lo)  # unsigned indices, as in _psm_row_body
    one = np.uint64(1)
    two = np.uint64(2)
    for i in range(hi - lo):
        z = base + np.uint64(i)
        if local:
            _plane_node(s, y, y, y, z + one, z + one, z + one, lam_e, lam_o, gx, gy, gz, se,
                        so, forced)
        else:
            _plane_node(s, y, ym, yp, z + one, z, z + two, lam_e, lam_o, gx, gy, gz, se, so,
                        forced)


_ROW = dict(cache=True, error_model="numpy", pipeline_class=_NoAliasCompiler)


@numba.njit(**_ROW)
def _psm_local(s, y, ym, yp, lo, hi, lam_e, lam_o, gx, gy, gz, bp, sx, sy, sz, ox, oy, oz):
    _psm_row_body(s, y, ym, yp, lo, hi, lam_e, lam_o, 0.0, 0.0, 0.0, bp, sx, sy, sz, ox, oy, oz,
                  True, False)


@numba.njit(**_ROW)
def _psm_local_forced(s, y, ym, yp, lo, hi, lam_e, lam_o, gx, gy, gz, bp, sx, sy, sz, ox, oy, oz):
    _psm_row_body(s, y, ym, yp, lo, hi, lam_e, lam_o, gx, gy, gz, bp, sx, sy, sz, ox, oy, oz,
                  True, True)


@numba.njit(**_ROW)
def _psm_push(s, y, ym, yp, lo, hi, lam_e, lam_o, gx, gy, gz, bp, sx, sy, sz, ox, oy, oz):
    _psm_row_body(s, y, ym, yp, lo, hi, lam_e, lam_o, 0.0, 0.0, 0.0, bp, sx, sy, sz, ox, oy, oz,
                  False, False)


@numba.njit(**_ROW)
def _psm_push_forced(s, y, ym, yp, lo, hi, lam_e, lam_o, gx, gy, gz, bp, sx, sy, sz, ox, oy, oz):
    _psm_row_body(s, y, ym, yp, lo, hi, lam_e, lam_o, gx, gy, gz, bp, sx, sy, sz, ox, oy, oz,
                  False, True)


@numba.njit(**_ROW)
def _fluid_local(s, y, ym, yp, lo, hi, lam_e, lam_o, gx, gy, gz):
    _fluid_row_body(s, y, ym, yp, lo, hi, lam_e, lam_o, 0.0, 0.0, 0.0, True, False)


@numba.njit(**_ROW)
def _fluid_local_forced(s, y, ym, yp, lo, hi, lam_e, lam_o, gx, gy, gz):
    _fluid_row_body(s, y, ym, yp, lo, hi, lam_e, lam_o, gx, gy, gz, True, True)


@numba.njit(**_ROW)
def _fluid_push(s, y, ym, yp, lo, hi, lam_e, lam_o, gx, gy, gz):
    _fluid_row_body(s, y, ym, yp, lo, hi, lam_e, lam_o, 0.0, 0.0, 0.0, False, False)


@numba.njit(**_ROW)
def _fluid_push_forced(s, y, ym, yp, lo, hi, lam_e, lam_o, gx, gy, gz):
    _fluid_row_body(s, y, ym, yp, lo, hi, lam_e, lam_o, gx, gy, gz, False, True)


@numba.njit(inline="always", cache=True)
def _rows3(s, y, ym, yp, lo, hi, lam_e, lam_o, gx, gy, gz, bp, us, out, local, forced):
    """Row ``y``: plain nodes before ``lo`` and from ``hi`` on, solid-blended in between."""
    nz = us.shape[1]
    sx, sy, sz = us[0], us[1], us[2]
    ox, oy, oz = out[0], out[1], out[2]
    if local:
        if forced:
            _fluid_local_forced(s, y, ym, yp, 0, lo, lam_e, lam_o, gx, gy, gz)
            _psm_local_forced(s, y, ym, yp, lo, hi, lam_e, lam_o, gx, gy, gz, bp, sx, sy, sz,
                              ox, oy, oz)
            _fluid_local_forced(s, y, ym, yp, hi, nz, lam_e, lam_o, gx, gy, gz)
        else:
            _fluid_local(s, y, ym, yp, 0, lo, lam_e, lam_o, gx, gy, gz)
            _psm_local(s, y, ym, yp, lo, hi, lam_e, lam_o, gx, gy, gz, bp, sx, sy, sz,
                              ox, oy, oz)
            _fluid_local(s, y, ym, yp, hi, nz, lam_e, lam_o, gx, gy, gz)
    elif forced:
        _fluid_push_forced(s, y, ym, yp, 0, lo, lam_e, lam_o, gx, gy, gz)
        _psm_push_forced(s, y, ym, yp, lo, hi, lam_e, lam_o, gx, gy, gz, bp, sx, sy, sz,
                              ox, oy, oz)
        _fluid_push_forced(s, y, ym, yp, hi, nz, lam_e, lam_o, gx, gy, gz)
    else:
        _fluid_push(s, y, ym, yp, 0, lo, lam_e, lam_o, gx, gy, gz)
        _psm_push(s, y, ym, yp, lo, hi, lam_e, lam_o, gx, gy, gz, bp, sx, sy, sz,
                              ox, oy, oz)
        _fluid_push(s, y, ym, yp, hi, nz, lam_e, lam_o, gx, gy, gz)


@numba.njit(cache=True, error_model="numpy")
def _row_solid(op, y, px, positions, velocities, omegas, nx, ny, nz, us):
    """The solid velocity ``u_s = V + Omega x r`` of every covered node of row ``y`` of plane
    ``px`` into ``us`` (0 elsewhere); returns the covered range ``(lo, hi)`` (empty: lo = hi)."""
    lo = nz
    hi = 0
    for z in range(nz):
        p = op[y, z]
        if p < 0:
            us[0, z] = 0.0
            us[1, z] = 0.0
            us[2, z] = 0.0
            continue
        lo = min(lo, z)
        hi = z + 1
        rx = _wrap(px - positions[p, 0], nx)
        ry = _wrap(y - positions[p, 1], ny)
        rz = _wrap(z - positions[p, 2], nz)
        wx, wy, wz = omegas[p, 0], omegas[p, 1], omegas[p, 2]
        us[0, z] = velocities[p, 0] + wy * rz - wz * ry
        us[1, z] = velocities[p, 1] + wz * rx - wx * rz
        us[2, z] = velocities[p, 2] + wx * ry - wy * rx
    return lo, hi


@numba.njit(cache=True, error_model="numpy")
def _row_sums(op, y, px, lo, hi, positions, nx, ny, nz, margin, out, acc):
    """Add the forces ``out`` of the covered nodes ``lo <= z < hi`` of row ``y`` and their
    torques about the centres to their spheres' ``acc[p, t]``."""
    for z in range(lo, hi):
        p = op[y, z]
        if p < 0:
            continue
        fx = out[0, z]
        fy = out[1, z]
        fz = out[2, z]
        cx = positions[p, 0]
        rx = _wrap(px - cx, nx)
        ry = _wrap(y - positions[p, 1], ny)
        rz = _wrap(z - positions[p, 2], nz)
        t = px - int(math.floor(cx)) + margin
        t += nx * (t < 0) - nx * (t >= nx)
        acc[p, t, 0] += fx
        acc[p, t, 1] += fy
        acc[p, t, 2] += fz
        acc[p, t, 3] += ry * fz - rz * fy
        acc[p, t, 4] += rz * fx - rx * fz
        acc[p, t, 5] += rx * fy - ry * fx


@numba.njit(parallel=True, cache=True)
def _sweep(rows, owner, b, lam_e, lam_o, gx, gy, gz, forced, pushed, positions, velocities,
           omegas, margin, acc):
    nx, ny, nz = owner.shape
    for x in prange(nx):
        us = np.empty((3, nz))
        out = np.empty((3, nz))
        s = _own_planes(rows, x) if pushed else _neighbour_planes(rows, x, nx)
        op = owner[x]
        bp = b[x]
        for y in range(ny):
            if pushed:
                ym = y
                yp = y
            else:
                yp = y + 1 if y + 1 < ny else 0
                ym = y - 1 if y > 0 else ny - 1
                _fill_halos(s, y, ym, yp, nz)
            lo, hi = _row_solid(op, y, x, positions, velocities, omegas, nx, ny, nz, us)
            if lo >= hi:
                lo = nz
                hi = nz
            _rows3(s, y, ym, yp, lo, hi, lam_e, lam_o, gx, gy, gz, bp[y], us, out, pushed,
                   forced)
            if lo < hi:
                _row_sums(op, y, x, lo, hi, positions, nx, ny, nz, margin, out, acc)
            if not pushed:
                _flush_halos(s, y, ym, yp, nz)


def psm_stream_collide(f, lam_e: float, lam_o: float, pushed: bool, b: np.ndarray,
                       owner: np.ndarray, positions: np.ndarray, velocities: np.ndarray,
                       omegas: np.ndarray, radius: float, acc: np.ndarray,
                       force: tuple[float, float, float] | None = None,
                       ) -> tuple[np.ndarray, np.ndarray]:
    """One PSM step of ``f`` in place (module doc): every node streamed and collided, the
    covered ones blended with the solid collision of their sphere.

    ``f`` in the layout ``pushed`` (:mod:`.layout`, made by :func:`.kernels_cpu.padded_like`);
    ``b`` and ``owner`` from :func:`solid_fraction` for spheres of input ``radius`` at
    ``positions`` with ``velocities`` and ``omegas`` (N, 3); ``acc`` the zeroed work array of
    :func:`.coupled_sweep.sphere_sums`, returned zeroed; ``force`` an optional uniform body
    force density (Guo). Returns the hydrodynamic force and torque on each sphere, (N, 3)
    each (momentum per step).
    """
    rows, margin = checked_sweep_arguments(f, {"b": b, "owner": owner}, positions.shape[0],
                                           radius, acc)
    g = (0.0, 0.0, 0.0) if force is None else tuple(float(v) for v in force)
    _sweep(rows, owner, b, float(lam_e), float(lam_o), g[0], g[1], g[2], force is not None,
           bool(pushed), positions, velocities, omegas, margin, acc)
    return sphere_totals(acc)
