"""Fluid kernels on the CPU (numba, parallel over x): pull-stream and TRT collision in place.

Storage: one population array ``f[slot, x, y, z]``, streamed in place (the AA pattern,
:mod:`.layout`): a step from the pushed layout collides every node on its own slots, a step
from the local layout pulls each node's populations from its neighbours, collides and writes
them back where it read them. Periodic in all three directions. Solid nodes
(``solid[x, y, z] != 0``) are skipped; the places of their post-collision populations act as
ghost cells into which link bounce-back (:mod:`.bounce_back`) writes the reflected populations
before the step. The forced variant adds a uniform body force density ``g`` (lattice units,
momentum per node per step) with Guo's scheme split into TRT parts: ``u = (j + g/2)/rho``,
source ``(1 - lambda_e/2) w_q (9 (c.u)(c.g) - 3 u.g) + (1 - lambda_o/2) 3 w_q c.g``.
With float32 storage the moments are summed in float32 and the collision is evaluated in
float64 (the constants are float64); with float64 storage everything is float64.

The collision is written once, in plain Python (:func:`collide`: 19 populations in, 19 out),
and compiled both here and, inside :func:`collide_node_local` and
:func:`stream_collide_node_in_place`, as a CUDA device function. The CPU kernels hand each x
plane to a function compiled with ``noalias`` arguments, whose z loop LLVM vectorises (4
float64 or 8 float32 nodes per instruction); the CPU population arrays keep one halo element at
each end of every z row, which the streaming step fills with the row's periodic neighbour
before the row and copies back after it, and are padded in memory (:func:`padded_like`) so that
the rows of one z loop do not evict each other from the caches. docs/dns.md says what limits
the kernel. Every kernel is compiled on first use (``cache=True``), not at import.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import prange
from numba.core.compiler import CompilerBase, DefaultPassBuilder
from numba.core.imputils import impl_ret_borrowed
from numba.extending import intrinsic

from hcsflow.backends.dns.lattice import OPPOSITE, VELOCITIES, WEIGHTS
from hcsflow.backends.dns.layout import post_slot

W0 = 1.0 / 3.0
W1 = 1.0 / 18.0
W2 = 1.0 / 36.0


@numba.njit(inline="always", cache=True)
def trt_pair(s, d, cu, ke, ko, be, ce, ro, cg, wse, wso, ug, forced):
    """TRT collision of one pair of opposite directions ``(q, qbar)``: returns their new values.

    ``s = f_q + f_qbar`` and ``d = f_q - f_qbar`` of the pulled populations, ``cu = c_q.u``.
    The even part relaxes at ``lambda_e`` to ``f^eq+ = w rho (1 - 1.5 u^2 + 4.5 cu^2)``, the odd
    part at ``lambda_o`` to ``f^eq- = 3 w rho cu``: with ``f^+ = s/2``, ``f^- = d/2``,
    ``p = (1 - lambda_e) s/2 + lambda_e f^eq+`` and ``m = (1 - lambda_o) d/2 + lambda_o f^eq-``
    the new values are ``p + m`` and ``p - m``. The caller passes ``ke = (1 - lambda_e)/2``,
    ``ko = (1 - lambda_o)/2``, ``be = lambda_e w rho (1 - 1.5 u^2)``, ``ce = 4.5 lambda_e w rho``,
    ``ro = 3 lambda_o w rho``; with ``forced``, Guo's source in the same parts
    (``wse = (1 - lambda_e/2) w``, ``wso = (1 - lambda_o/2) w``, ``cg = c_q.g``, ``ug = u.g``).
    A numba function, so that both the CPU node update and its CUDA device compilation call it.
    """
    p = ke * s + (be + ce * (cu * cu))
    m = ko * d + ro * cu
    if forced:
        p = p + wse * (9.0 * cu * cg - 3.0 * ug)
        m = m + wso * 3.0 * cg
    return p + m, p - m


@numba.njit(inline="always", cache=True, error_model="numpy")
def collide(f0, f1, f2, f3, f4, f5, f6, f7, f8, f9, f10, f11, f12, f13, f14, f15, f16, f17, f18,
            lam_e, lam_o, gx, gy, gz, se, so, forced):
    """TRT collision of one node: the 19 pulled populations in, the 19 new ones out (a tuple).

    The one definition of the collision, called by the CPU plane kernels here and, through
    :func:`collide_node_local` and :func:`stream_collide_node_in_place`, by the CUDA kernels.
    Sums and differences of the nine pairs of opposite directions first; from them the moments
    ``rho = sum_q f_q``, ``j = sum_q f_q c_q`` (summed as trees, so that the chains of dependent
    additions stay short) and the velocity ``u = j/rho`` (with ``forced``: ``u = (j + g/2)/rho``);
    then :func:`trt_pair` for the nine pairs, and ``f_0`` relaxes at ``lambda_e`` to
    ``w_0 rho (1 - 1.5 u^2)``. The factors that do not depend on the direction are computed once
    per node: about 155 floating-point operations per node. ``forced`` is a constant of each
    kernel, so that the compiler drops the other branch; ``se = 1 - lambda_e/2``,
    ``so = 1 - lambda_o/2``. Lattice units.
    """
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
    inv_rho = 1.0 / rho
    ug = 0.0
    if forced:
        ux = (jx + 0.5 * gx) * inv_rho
        uy = (jy + 0.5 * gy) * inv_rho
        uz = (jz + 0.5 * gz) * inv_rho
        ug = ux * gx + uy * gy + uz * gz
    else:
        ux = jx * inv_rho
        uy = jy * inv_rho
        uz = jz * inv_rho
    usq = 1.0 - 1.5 * ((ux * ux + uy * uy) + uz * uz)
    ke = 0.5 - 0.5 * lam_e
    ko = 0.5 - 0.5 * lam_o
    re1 = (lam_e * W1) * rho
    re2 = (lam_e * W2) * rho
    be1 = re1 * usq
    be2 = re2 * usq
    ce1 = 4.5 * re1
    ce2 = 4.5 * re2
    ro1 = (3.0 * W1 * lam_o) * rho
    ro2 = (3.0 * W2 * lam_o) * rho
    wse1 = se * W1
    wse2 = se * W2
    wso1 = so * W1
    wso2 = so * W2
    n0 = (1.0 - lam_e) * f0 + (lam_e * W0) * rho * usq
    if forced:
        n0 = n0 - se * W0 * 3.0 * ug
    n1, n2 = trt_pair(s1, d1, ux, ke, ko, be1, ce1, ro1, gx, wse1, wso1, ug, forced)
    n3, n4 = trt_pair(s3, d3, uy, ke, ko, be1, ce1, ro1, gy, wse1, wso1, ug, forced)
    n5, n6 = trt_pair(s5, d5, uz, ke, ko, be1, ce1, ro1, gz, wse1, wso1, ug, forced)
    n7, n8 = trt_pair(s7, d7, ux + uy, ke, ko, be2, ce2, ro2, gx + gy, wse2, wso2, ug, forced)
    n9, n10 = trt_pair(s9, d9, ux - uy, ke, ko, be2, ce2, ro2, gx - gy, wse2, wso2, ug, forced)
    n11, n12 = trt_pair(s11, d11, ux + uz, ke, ko, be2, ce2, ro2, gx + gz, wse2, wso2, ug,
                        forced)
    n13, n14 = trt_pair(s13, d13, ux - uz, ke, ko, be2, ce2, ro2, gx - gz, wse2, wso2, ug,
                        forced)
    n15, n16 = trt_pair(s15, d15, uy + uz, ke, ko, be2, ce2, ro2, gy + gz, wse2, wso2, ug,
                        forced)
    n17, n18 = trt_pair(s17, d17, uy - uz, ke, ko, be2, ce2, ro2, gy - gz, wse2, wso2, ug,
                        forced)
    return (n0, n1, n2, n3, n4, n5, n6, n7, n8, n9, n10, n11, n12, n13, n14, n15, n16, n17, n18)


def collide_node_local(f, x, y, z, lam_e, lam_o, gx, gy, gz, se, so, forced):
    """Collide node ``(x, y, z)`` in place, from the pushed into the local layout (:mod:`.layout`).

    Reads the node's incoming populations ``f[q, x, y, z]``, collides (:func:`collide`) and
    writes each new ``f*_q`` into slot ``qbar`` of the same node. Compiled as a CUDA device
    function in :mod:`.kernels_cuda` (one thread per node); the CPU kernels do the same per x
    plane (:func:`_plane_node`), so that both run the same :func:`collide`.
    """
    n = collide(f[0, x, y, z], f[1, x, y, z], f[2, x, y, z], f[3, x, y, z], f[4, x, y, z],
                f[5, x, y, z], f[6, x, y, z], f[7, x, y, z], f[8, x, y, z], f[9, x, y, z],
                f[10, x, y, z], f[11, x, y, z], f[12, x, y, z], f[13, x, y, z], f[14, x, y, z],
                f[15, x, y, z], f[16, x, y, z], f[17, x, y, z], f[18, x, y, z], lam_e, lam_o,
                gx, gy, gz, se, so, forced)
    f[0, x, y, z] = n[0]
    f[2, x, y, z] = n[1]
    f[1, x, y, z] = n[2]
    f[4, x, y, z] = n[3]
    f[3, x, y, z] = n[4]
    f[6, x, y, z] = n[5]
    f[5, x, y, z] = n[6]
    f[8, x, y, z] = n[7]
    f[7, x, y, z] = n[8]
    f[10, x, y, z] = n[9]
    f[9, x, y, z] = n[10]
    f[12, x, y, z] = n[11]
    f[11, x, y, z] = n[12]
    f[14, x, y, z] = n[13]
    f[13, x, y, z] = n[14]
    f[16, x, y, z] = n[15]
    f[15, x, y, z] = n[16]
    f[18, x, y, z] = n[17]
    f[17, x, y, z] = n[18]


def stream_collide_node_in_place(f, x, y, z, xm, xp, ym, yp, zm, zp, lam_e, lam_o,
                                 gx, gy, gz, se, so, forced):
    """Stream and collide node ``(x, y, z)`` in place, from the local into the pushed layout.

    Pulls ``f*_q(x - c_q)`` from slot ``qbar`` of node ``x - c_q`` (neighbours given),
    collides (:func:`collide`) and writes the new ``f*_q(x)`` into slot ``q`` of node
    ``x + c_q``: the place it read ``f*_qbar(x + c_q)`` from, so the node touches only its own
    places (:mod:`.layout`). Compiled as a CUDA device function in :mod:`.kernels_cuda`; the
    CPU kernels do the same per x plane (:func:`_plane_node`).
    """
    n = collide(f[0, x, y, z], f[2, xm, y, z], f[1, xp, y, z], f[4, x, ym, z], f[3, x, yp, z],
                f[6, x, y, zm], f[5, x, y, zp], f[8, xm, ym, z], f[7, xp, yp, z],
                f[10, xm, yp, z], f[9, xp, ym, z], f[12, xm, y, zm], f[11, xp, y, zp],
                f[14, xm, y, zp], f[13, xp, y, zm], f[16, x, ym, zm], f[15, x, yp, zp],
                f[18, x, ym, zp], f[17, x, yp, zm], lam_e, lam_o, gx, gy, gz, se, so, forced)
    f[0, x, y, z] = n[0]
    f[1, xp, y, z] = n[1]
    f[2, xm, y, z] = n[2]
    f[3, x, yp, z] = n[3]
    f[4, x, ym, z] = n[4]
    f[5, x, y, zp] = n[5]
    f[6, x, y, zm] = n[6]
    f[7, xp, yp, z] = n[7]
    f[8, xm, ym, z] = n[8]
    f[9, xp, ym, z] = n[9]
    f[10, xm, yp, z] = n[10]
    f[11, xp, y, zp] = n[11]
    f[12, xm, y, zm] = n[12]
    f[13, xp, y, zm] = n[13]
    f[14, xm, y, zp] = n[14]
    f[15, x, yp, zp] = n[15]
    f[16, x, ym, zm] = n[16]
    f[17, x, yp, zm] = n[17]
    f[18, x, ym, zp] = n[18]


# --- the CPU kernels -----------------------------------------------------------------------
#
# Per x plane, one call of a plane function (:func:`_local_plain` and the others) that gets the
# 19 planes it reads and writes as separate 2D arrays and is compiled with every array argument
# marked ``noalias`` (:class:`_NoAliasCompiler`): only then can LLVM vectorise the z loop
# (without it, it would need a run-time overlap check for each pair of rows and gives up).
# Each plane is passed once and is both read and written, each node at its own places only
# (:mod:`.layout`), so no element is touched by two iterations of the loop. The planes are those
# of the rows with their halo elements (:func:`padded_like`), so that the z loop of the
# streaming step covers every node of a row, the periodic neighbours included. The node update
# inside is :func:`collide`.


class _NoAliasCompiler(CompilerBase):
    """Numba's nopython pipeline with ``noalias`` on every pointer argument of the function.

    Only for functions whose array arguments never overlap: the plane functions below, which
    get 19 distinct planes of one population array (:func:`_own_planes`,
    :func:`_neighbour_planes`).
    """

    def define_pipelines(self):
        self.state.flags.noalias = True
        return [DefaultPassBuilder.define_nopython_pipeline(self.state)]


@intrinsic
def _as_c(typingctx, arr):
    """The same array typed C-contiguous: for a plane of a padded population array.

    :func:`padded_like` pads rows, planes and directions, so that ``rows[q, x]`` is a
    C-contiguous 2D array while ``rows`` itself is not; numba types the plane by its parent's
    layout (``A``), which would keep LLVM from vectorising. Callers guarantee contiguity
    (:func:`_rows`).
    """
    result = arr.copy(layout="C")

    def codegen(context, builder, sig, args):
        return impl_ret_borrowed(context, builder, result, args[0])

    return result(arr), codegen


@numba.njit(inline="always", cache=True)
def _own_planes(f, x):
    """The planes ``f[q, x]`` of every slot ``q``: what the local collision reads and writes."""
    return (_as_c(f[0, x]), _as_c(f[1, x]), _as_c(f[2, x]), _as_c(f[3, x]), _as_c(f[4, x]),
            _as_c(f[5, x]), _as_c(f[6, x]), _as_c(f[7, x]), _as_c(f[8, x]), _as_c(f[9, x]),
            _as_c(f[10, x]), _as_c(f[11, x]), _as_c(f[12, x]), _as_c(f[13, x]),
            _as_c(f[14, x]), _as_c(f[15, x]), _as_c(f[16, x]), _as_c(f[17, x]),
            _as_c(f[18, x]))


@numba.njit(inline="always", cache=True)
def _neighbour_planes(f, x, nx):
    """``s[q] = f[qbar, x - c_qx]``: the plane the streaming step of plane ``x`` pulls ``f_q``
    from, and into which it writes ``f*_qbar``."""
    xp = x + 1 if x + 1 < nx else 0
    xm = x - 1 if x > 0 else nx - 1
    return (_as_c(f[0, x]), _as_c(f[2, xm]), _as_c(f[1, xp]), _as_c(f[4, x]), _as_c(f[3, x]),
            _as_c(f[6, x]), _as_c(f[5, x]), _as_c(f[8, xm]), _as_c(f[7, xp]),
            _as_c(f[10, xm]), _as_c(f[9, xp]), _as_c(f[12, xm]), _as_c(f[11, xp]),
            _as_c(f[14, xm]), _as_c(f[13, xp]), _as_c(f[16, x]), _as_c(f[15, x]),
            _as_c(f[18, x]), _as_c(f[17, x]))


@numba.njit(inline="always", cache=True, error_model="numpy")
def _plane_node(s, y, ym, yp, zz, zm, zp, lam_e, lam_o, gx, gy, gz, se, so, forced):
    """One node of an x plane in place: reads ``f_q`` from plane ``s[q]`` at row ``y - c_qy``
    and element ``zz - c_qz`` (rows ``ym``, ``y``, ``yp``; elements ``zm``, ``zz``, ``zp``),
    collides, and writes ``f*_q`` where ``f_qbar`` came from.

    With the planes of :func:`_neighbour_planes` (``s[q] = f[qbar, x - c_qx]``) and the
    neighbours of the node this is :func:`stream_collide_node_in_place`; with the node's own
    planes (:func:`_own_planes`) and every neighbour the node itself it is
    :func:`collide_node_local`. Elements are those of the rows with halos (the node ``z`` of
    a row sits at ``z + 1``).
    """
    n = collide(s[0][y, zz], s[1][y, zz], s[2][y, zz], s[3][ym, zz], s[4][yp, zz], s[5][y, zm],
                s[6][y, zp], s[7][ym, zz], s[8][yp, zz], s[9][yp, zz], s[10][ym, zz],
                s[11][y, zm], s[12][y, zp], s[13][y, zp], s[14][y, zm], s[15][ym, zm],
                s[16][yp, zp], s[17][ym, zp], s[18][yp, zm], lam_e, lam_o, gx, gy, gz, se, so,
                forced)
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


@numba.njit(inline="always", cache=True)
def _fill_halos(s, y, ym, yp, nz):
    """Copy into the halos of the ten rows that destination row ``y`` reads at z - 1
    (``c_qz = +1``: directions 5, 11, 14, 15, 18) or z + 1 (``c_qz = -1``: 6, 12, 13, 16, 17)
    the row's periodic neighbour (the last node before the row, the first after it).

    Each of these rows is read and written by exactly one destination row (row ``y - c_qy`` of
    plane ``x - c_qx`` by row ``y`` of plane ``x``), so the thread that handles that row is the
    only one that touches these halos in a sweep.
    """
    s[5][y, 0] = s[5][y, nz]
    s[11][y, 0] = s[11][y, nz]
    s[14][y, 0] = s[14][y, nz]
    s[15][ym, 0] = s[15][ym, nz]
    s[18][yp, 0] = s[18][yp, nz]
    s[6][y, nz + 1] = s[6][y, 1]
    s[12][y, nz + 1] = s[12][y, 1]
    s[13][y, nz + 1] = s[13][y, 1]
    s[16][yp, nz + 1] = s[16][yp, 1]
    s[17][ym, nz + 1] = s[17][ym, 1]


@numba.njit(inline="always", cache=True)
def _flush_halos(s, y, ym, yp, nz):
    """After the row: the halos of :func:`_fill_halos`, which the row's end nodes wrote their
    wrap-around populations into, back into the nodes they stand for."""
    s[5][y, nz] = s[5][y, 0]
    s[11][y, nz] = s[11][y, 0]
    s[14][y, nz] = s[14][y, 0]
    s[15][ym, nz] = s[15][ym, 0]
    s[18][yp, nz] = s[18][yp, 0]
    s[6][y, 1] = s[6][y, nz + 1]
    s[12][y, 1] = s[12][y, nz + 1]
    s[13][y, 1] = s[13][y, nz + 1]
    s[16][yp, 1] = s[16][yp, nz + 1]
    s[17][ym, 1] = s[17][ym, nz + 1]


@numba.njit(inline="always", cache=True, error_model="numpy")
def _local_body(p, solid, lam_e, lam_o, gx, gy, gz, masked, forced):
    """The local collision of one x plane, row by row (the z loop LLVM vectorises)."""
    se = 1.0 - 0.5 * lam_e
    so = 1.0 - 0.5 * lam_o
    ny = p[0].shape[0]
    nz = p[0].shape[1] - 2
    for y in range(ny):
        for z in range(nz):
            if masked and solid[y, z]:
                continue
            _plane_node(p, y, y, y, z + 1, z + 1, z + 1, lam_e, lam_o, gx, gy, gz, se, so,
                        forced)


@numba.njit(inline="always", cache=True, error_model="numpy")
def _push_body(s, solid, lam_e, lam_o, gx, gy, gz, masked, forced):
    """The streaming step of one x plane: per row, the halos in, the nodes, the halos out.

    Every node exactly once (in place, a node computed twice would collide twice).
    """
    se = 1.0 - 0.5 * lam_e
    so = 1.0 - 0.5 * lam_o
    ny = s[0].shape[0]
    nz = s[0].shape[1] - 2
    for y in range(ny):
        yp = y + 1 if y + 1 < ny else 0
        ym = y - 1 if y > 0 else ny - 1
        _fill_halos(s, y, ym, yp, nz)
        for z in range(nz):
            if masked and solid[y, z]:
                continue
            _plane_node(s, y, ym, yp, z + 1, z, z + 2, lam_e, lam_o, gx, gy, gz, se, so,
                        forced)
        _flush_halos(s, y, ym, yp, nz)


@numba.njit(cache=True, error_model="numpy", pipeline_class=_NoAliasCompiler)
def _local_plain(p, solid, lam_e, lam_o, gx, gy, gz):
    _local_body(p, solid, lam_e, lam_o, 0.0, 0.0, 0.0, False, False)


@numba.njit(cache=True, error_model="numpy", pipeline_class=_NoAliasCompiler)
def _local_masked(p, solid, lam_e, lam_o, gx, gy, gz):
    _local_body(p, solid, lam_e, lam_o, 0.0, 0.0, 0.0, True, False)


@numba.njit(cache=True, error_model="numpy", pipeline_class=_NoAliasCompiler)
def _local_forced(p, solid, lam_e, lam_o, gx, gy, gz):
    _local_body(p, solid, lam_e, lam_o, gx, gy, gz, True, True)


@numba.njit(cache=True, error_model="numpy", pipeline_class=_NoAliasCompiler)
def _push_plain(s, solid, lam_e, lam_o, gx, gy, gz):
    _push_body(s, solid, lam_e, lam_o, 0.0, 0.0, 0.0, False, False)


@numba.njit(cache=True, error_model="numpy", pipeline_class=_NoAliasCompiler)
def _push_masked(s, solid, lam_e, lam_o, gx, gy, gz):
    _push_body(s, solid, lam_e, lam_o, 0.0, 0.0, 0.0, True, False)


@numba.njit(cache=True, error_model="numpy", pipeline_class=_NoAliasCompiler)
def _push_forced(s, solid, lam_e, lam_o, gx, gy, gz):
    _push_body(s, solid, lam_e, lam_o, gx, gy, gz, True, True)


def _rows(f: np.ndarray) -> np.ndarray | None:
    """The rows of ``f`` with their halo elements, ``(19, nx, ny, nz + 2)``, or None.

    Only for arrays made by :func:`padded_like` (a view of the data of rows one element longer
    at each end, inside one buffer); anything else gives None.
    """
    owner = f.base
    item = f.itemsize
    q, nx, ny, nz = f.shape
    if (not isinstance(owner, np.ndarray) or not owner.flags.c_contiguous
            or owner.dtype != f.dtype or f.strides[3] != item
            or f.strides[2] != (nz + 2) * item or f.strides[1] < ny * f.strides[2]
            or f.strides[0] < nx * f.strides[1]):
        return None
    offset = f.ctypes.data - item - owner.ctypes.data
    last = sum((n - 1) * s for n, s in zip(f.shape[:3], f.strides[:3], strict=True))
    end = offset + last + (nz + 2) * item
    if offset < 0 or end > owner.nbytes:
        return None
    return np.ndarray((q, nx, ny, nz + 2), f.dtype, buffer=owner, offset=offset,
                      strides=f.strides)


def _check_populations(f: np.ndarray) -> np.ndarray:
    """The kernels' contract: a ``(19, nx, ny, nz)`` array made by :func:`padded_like`.

    Returns its rows with halos (:func:`_rows`).
    """
    if f.ndim != 4 or f.shape[0] != 19:
        raise ValueError(f"f {f.shape} must be a (19, nx, ny, nz) population array")
    rows = _rows(f)
    if rows is None:
        raise ValueError("f must be a population array made by kernels_cpu.padded_like "
                         f"(rows with halos), strides {f.strides}")
    return rows


@numba.njit(parallel=True, cache=True)
def _collide_local(f, lam_e, lam_o, gx, gy, gz, solid, kind):
    for x in prange(f.shape[1]):
        p = _own_planes(f, x)
        if kind == 0:
            _local_plain(p, solid[0], lam_e, lam_o, gx, gy, gz)
        elif kind == 1:
            _local_masked(p, solid[x], lam_e, lam_o, gx, gy, gz)
        else:
            _local_forced(p, solid[x], lam_e, lam_o, gx, gy, gz)


@numba.njit(parallel=True, cache=True)
def _stream_in_place(f, lam_e, lam_o, gx, gy, gz, solid, kind):
    for x in prange(f.shape[1]):
        s = _neighbour_planes(f, x, f.shape[1])
        if kind == 0:
            _push_plain(s, solid[0], lam_e, lam_o, gx, gy, gz)
        elif kind == 1:
            _push_masked(s, solid[x], lam_e, lam_o, gx, gy, gz)
        else:
            _push_forced(s, solid[x], lam_e, lam_o, gx, gy, gz)


def stream_collide(f: np.ndarray, lam_e: float, lam_o: float, pushed: bool,
                   solid: np.ndarray | None = None,
                   force: tuple[float, float, float] | None = None) -> None:
    """One lattice time step of ``f`` in place: pull-stream and TRT collision (AA pattern).

    ``pushed`` is the layout ``f`` is in (:mod:`.layout`); after the call it is in the other
    one. From the pushed layout every node collides on its own slots; from the local layout
    every node pulls from its neighbours, collides and pushes back. With ``solid`` only the
    fluid nodes (``solid == 0``) are updated; with ``force`` (lattice units, momentum per node
    per step) Guo's source is added (a solid mask of zeros is used if none is given).
    """
    rows = _check_populations(f)
    kind = 0 if solid is None and force is None else (1 if force is None else 2)
    if solid is None:
        solid = np.zeros((1, 1, 1) if kind == 0 else f.shape[1:], np.uint8)
    elif solid.shape != f.shape[1:]:
        raise ValueError(f"solid {solid.shape} must have the shape {f.shape[1:]} of the nodes")
    g = (0.0, 0.0, 0.0) if force is None else tuple(float(v) for v in force)
    kernel = _collide_local if pushed else _stream_in_place
    kernel(rows, float(lam_e), float(lam_o), g[0], g[1], g[2], np.ascontiguousarray(solid),
           kind)


PLANE_PAD_BYTES = 64
"""Padding after every x plane of a population array (one cache line), see :func:`padded_like`."""

DIRECTION_PAD_BYTES = 192
"""Padding after every direction's block (three cache lines), see :func:`padded_like`."""


def padded_like(f: np.ndarray) -> np.ndarray:
    """A zero-filled population array of ``f``'s shape and dtype, with halos and padding.

    Every z row is stored with one halo element at each end (``nz + 2`` elements), into which
    the kernels copy the row's periodic neighbours before they stream it, so that the vectorised
    z loop covers the wrap-around nodes too; :data:`PLANE_PAD_BYTES` after each x plane and
    :data:`DIRECTION_PAD_BYTES` after each direction's block keep the 38 rows of one z loop in
    different sets of the L1 and L2 caches (without them, a 64^3 box puts every plane at a
    multiple of 4 KiB: 42 instead of 69 MLUPS on one core). The array returned is a view of the
    nodes only (``f[q, x, y, z]`` as everywhere else); the halos are not part of it, and
    :func:`_rows` finds them again for the kernels.
    """
    q, nx, ny, nz = f.shape
    item = f.itemsize
    row = nz + 2
    plane = ny * row + PLANE_PAD_BYTES // item
    block = nx * plane + DIRECTION_PAD_BYTES // item
    buf = np.zeros((q, block), dtype=f.dtype)
    rows = buf[:, : nx * plane].reshape(q, nx, plane)[:, :, : ny * row].reshape(q, nx, ny, row)
    return rows[..., 1: nz + 1]


@numba.njit(parallel=True, cache=True)
def fill_equilibrium(f, rho, ux, uy, uz):
    """Set ``f[:, x, y, z] = f^eq(rho, u)`` for uniform ``rho, u`` (lattice units).

    For a uniform state the canonical and the pushed layout (:mod:`.layout`) are the same
    array, so this is the start of a :class:`.solver.Simulation` in either.
    """
    nx, ny, nz = f.shape[1], f.shape[2], f.shape[3]
    usq = ux * ux + uy * uy + uz * uz
    feq = np.empty(19)
    for q in range(19):
        cu = VELOCITIES[q, 0] * ux + VELOCITIES[q, 1] * uy + VELOCITIES[q, 2] * uz
        feq[q] = WEIGHTS[q] * rho * (1.0 + 3.0 * cu + 4.5 * cu * cu - 1.5 * usq)
    for x in prange(nx):
        for y in range(ny):
            for z in range(nz):
                for q in range(19):
                    f[q, x, y, z] = feq[q]


@numba.njit(inline="always", cache=True)
def shift_node(f, x, y, z, dux, duy, duz, pushed):
    """Add ``du`` to the velocity of node ``(x, y, z)``, keeping its density.

    ``f*_q += 3 w_q rho (c_q . du)`` with ``rho = sum_q f*_q`` of the node (found in ``f``'s
    layout by :func:`.layout.post_slot`): the node's mass is unchanged (``sum_q w_q c_q = 0``)
    and its momentum changes by exactly ``rho du`` (``sum_q 3 w_q c_q c_q = I``). The node
    changes only its own places. The one definition: :func:`shift_velocity` here and, compiled
    as a device function, the CUDA drift removal.
    """
    nx, ny, nz = f.shape[1], f.shape[2], f.shape[3]
    rho = 0.0
    for q in range(19):
        sq, sx, sy, sz = post_slot(q, x, y, z, nx, ny, nz, pushed)
        rho += np.float64(f[sq, sx, sy, sz])
    for q in range(1, 19):
        cu = VELOCITIES[q, 0] * dux + VELOCITIES[q, 1] * duy + VELOCITIES[q, 2] * duz
        sq, sx, sy, sz = post_slot(q, x, y, z, nx, ny, nz, pushed)
        f[sq, sx, sy, sz] += 3.0 * WEIGHTS[q] * rho * cu


@numba.njit(parallel=True, cache=True)
def shift_velocity(f, solid, dux, duy, duz, pushed):
    """Add ``du`` to the velocity of every fluid node (:func:`shift_node`), so the fluid
    momentum changes by ``M_fluid du``. Used by the drift removal (the paper's flux
    renormalisation); lattice units.
    """
    nx, ny, nz = f.shape[1], f.shape[2], f.shape[3]
    for xu in prange(nx):
        x = np.int64(xu)  # a prange index may be unsigned: x + c_q would be a float
        for y in range(ny):
            for z in range(nz):
                if not solid[x, y, z]:
                    shift_node(f, x, y, z, dux, duy, duz, pushed)


@numba.njit(parallel=True, cache=True)
def fluid_totals(f, solid, use_mask):
    """Totals over fluid nodes: ``(mass, jx, jy, jz, n_fluid)`` with ``j = sum_q f_q c_q``.

    ``f`` holds post-collision populations in the canonical layout (a host copy,
    :func:`.layout.canonical`), whose moments equal those after streaming (the collision
    conserves mass and momentum at every node when no force acts).
    Each x plane is summed into its own slot, then the planes in order, so the sums do not
    depend on how the threads shared the planes. A prange scalar reduction here made the
    drift removal, and so a resumed run, differ from an uninterrupted one in the last bits
    now and then.
    """
    nx, ny, nz = f.shape[1], f.shape[2], f.shape[3]
    planes = np.zeros((nx, 4))
    counts = np.zeros(nx, np.int64)
    for x in prange(nx):
        mass = 0.0
        jx = 0.0
        jy = 0.0
        jz = 0.0
        count = 0
        for y in range(ny):
            for z in range(nz):
                if use_mask and solid[x, y, z]:
                    continue
                count += 1
                for q in range(19):
                    v = np.float64(f[q, x, y, z])
                    mass += v
                    jx += v * VELOCITIES[q, 0]
                    jy += v * VELOCITIES[q, 1]
                    jz += v * VELOCITIES[q, 2]
        planes[x, 0] = mass
        planes[x, 1] = jx
        planes[x, 2] = jy
        planes[x, 3] = jz
        counts[x] = count
    mass = 0.0
    jx = 0.0
    jy = 0.0
    jz = 0.0
    for x in range(nx):
        mass += planes[x, 0]
        jx += planes[x, 1]
        jy += planes[x, 2]
        jz += planes[x, 3]
    return mass, jx, jy, jz, counts.sum()


@numba.njit(parallel=True, cache=True)
def velocity_field(f, solid, gx, gy, gz, out):
    """Fluid density and velocity ``u = (j + g/2)/rho`` per node into ``out[4, x, y, z]``.

    Solid nodes get ``rho = 0, u = 0``.
    """
    nx, ny, nz = f.shape[1], f.shape[2], f.shape[3]
    for x in prange(nx):
        for y in range(ny):
            for z in range(nz):
                if solid[x, y, z]:
                    for a in range(4):
                        out[a, x, y, z] = 0.0
                    continue
                rho = 0.0
                jx = 0.0
                jy = 0.0
                jz = 0.0
                for q in range(19):
                    v = np.float64(f[q, x, y, z])
                    rho += v
                    jx += v * VELOCITIES[q, 0]
                    jy += v * VELOCITIES[q, 1]
                    jz += v * VELOCITIES[q, 2]
                out[0, x, y, z] = rho
                out[1, x, y, z] = (jx + 0.5 * gx) / rho
                out[2, x, y, z] = (jy + 0.5 * gy) / rho
                out[3, x, y, z] = (jz + 0.5 * gz) / rho


_OPP = OPPOSITE  # re-exported for the particle kernels
