"""Fluid kernels on the CPU (numba, parallel over x): fused pull-stream and TRT collision.

Storage: ``f[q, x, y, z]`` holds the post-collision populations of step ``n``; one call reads them
from ``f_src`` (pulling ``f_q(x - c_q)``), collides (TRT, :mod:`.lattice`) and writes the
post-collision populations of step ``n + 1`` into ``f_dst``. Periodic in all three directions.
Solid nodes (``solid[x, y, z] != 0``) are skipped; their slots of ``f_src`` act as ghost cells
into which link bounce-back (:mod:`.bounce_back`) writes the reflected populations before the
stream. The forced variant adds a uniform body force density ``g`` (lattice units, momentum per
node per step) with Guo's scheme split into TRT parts: ``u = (j + g/2)/rho``, source
``(1 - lambda_e/2) w_q (9 (c.u)(c.g) - 3 u.g) + (1 - lambda_o/2) 3 w_q c.g``.
With float32 storage the moments are summed in float32 and the collision is evaluated in
float64 (the constants are float64); with float64 storage everything is float64.

The collision is written once, in plain Python (:func:`collide`: 19 populations in, 19 out),
and compiled both here and, inside :func:`stream_collide_node`, as a CUDA device function. The
CPU kernels hand each x plane to a function compiled with ``noalias`` arguments, whose z loop
LLVM vectorises (4 float64 or 8 float32 nodes per instruction); the CPU population arrays keep
one halo element at each end of every z row, which the kernel fills with the row's periodic
neighbour before it streams the row, and are padded in memory (:func:`padded_like`) so that the
rows of one z loop do not evict each other from the caches. docs/dns.md says what limits the
kernel. Every kernel is compiled on first use (``cache=True``), not at import.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import prange
from numba.core.compiler import CompilerBase, DefaultPassBuilder
from numba.core.imputils import impl_ret_borrowed
from numba.extending import intrinsic

from hcsflow.backends.dns.lattice import OPPOSITE, VELOCITIES, WEIGHTS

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
    :func:`stream_collide_node`, by the CUDA kernels. Sums and differences of the nine pairs of
    opposite directions first; from them the moments ``rho = sum_q f_q``, ``j = sum_q f_q c_q``
    (summed as trees, so that the chains of dependent additions stay short) and the velocity
    ``u = j/rho`` (with ``forced``: ``u = (j + g/2)/rho``); then :func:`trt_pair` for the nine
    pairs, and ``f_0`` relaxes at ``lambda_e`` to ``w_0 rho (1 - 1.5 u^2)``. The factors that do
    not depend on the direction are computed once per node: about 155 floating-point operations
    per node. ``forced`` is a constant of each kernel, so that the compiler drops the other
    branch; ``se = 1 - lambda_e/2``, ``so = 1 - lambda_o/2``. Lattice units.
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


def stream_collide_node(f_src, f_dst, x, y, z, xm, xp, ym, yp, zm, zp, lam_e, lam_o,
                        gx, gy, gz, se, so, forced):
    """Pull-stream and TRT-collide node ``(x, y, z)`` of ``f[q, x, y, z]``; neighbours given.

    Reads ``f_q(x - c_q)`` from ``f_src``, collides (:func:`collide`) and writes the
    post-collision populations into ``f_dst``. Compiled as a CUDA device function in
    :mod:`.kernels_cuda` (one thread per node); the CPU kernels do the same per plane
    (:func:`_plane_body`), so that both run the same :func:`collide`.
    """
    n = collide(f_src[0, x, y, z], f_src[1, xm, y, z], f_src[2, xp, y, z],
                f_src[3, x, ym, z], f_src[4, x, yp, z], f_src[5, x, y, zm],
                f_src[6, x, y, zp], f_src[7, xm, ym, z], f_src[8, xp, yp, z],
                f_src[9, xm, yp, z], f_src[10, xp, ym, z], f_src[11, xm, y, zm],
                f_src[12, xp, y, zp], f_src[13, xm, y, zp], f_src[14, xp, y, zm],
                f_src[15, x, ym, zm], f_src[16, x, yp, zp], f_src[17, x, ym, zp],
                f_src[18, x, yp, zm], lam_e, lam_o, gx, gy, gz, se, so, forced)
    f_dst[0, x, y, z] = n[0]
    f_dst[1, x, y, z] = n[1]
    f_dst[2, x, y, z] = n[2]
    f_dst[3, x, y, z] = n[3]
    f_dst[4, x, y, z] = n[4]
    f_dst[5, x, y, z] = n[5]
    f_dst[6, x, y, z] = n[6]
    f_dst[7, x, y, z] = n[7]
    f_dst[8, x, y, z] = n[8]
    f_dst[9, x, y, z] = n[9]
    f_dst[10, x, y, z] = n[10]
    f_dst[11, x, y, z] = n[11]
    f_dst[12, x, y, z] = n[12]
    f_dst[13, x, y, z] = n[13]
    f_dst[14, x, y, z] = n[14]
    f_dst[15, x, y, z] = n[15]
    f_dst[16, x, y, z] = n[16]
    f_dst[17, x, y, z] = n[17]
    f_dst[18, x, y, z] = n[18]


# --- the CPU kernels -----------------------------------------------------------------------
#
# Per x plane, one call of a plane function (:func:`_plane_plain` and the others) that gets the
# 19 source planes it pulls from and the 19 destination planes as separate 2D arrays and is
# compiled with every array argument marked ``noalias`` (:class:`_NoAliasCompiler`): only then
# can LLVM vectorise the z loop (without it, it would need a run-time overlap check for each of
# the 19 x 19 pairs of rows and gives up). The planes are those of the rows with their halo
# elements (:func:`padded_like`), so that the z loop covers every node of a row, the periodic
# neighbours included. The node update inside is :func:`collide`.


class _NoAliasCompiler(CompilerBase):
    """Numba's nopython pipeline with ``noalias`` on every pointer argument of the function.

    Only for functions whose array arguments never overlap where one of them is written: the
    plane functions below (destination planes of ``f_dst``, source planes of ``f_src``, which
    :func:`_check_pair` keeps distinct).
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
def _planes(f_src, f_dst, x, nx):
    """The source planes ``f_src[q, x - c_qx]`` and destination planes ``f_dst[q, x]``."""
    xp = x + 1 if x + 1 < nx else 0
    xm = x - 1 if x > 0 else nx - 1
    src = (_as_c(f_src[0, x]), _as_c(f_src[1, xm]), _as_c(f_src[2, xp]), _as_c(f_src[3, x]),
           _as_c(f_src[4, x]), _as_c(f_src[5, x]), _as_c(f_src[6, x]), _as_c(f_src[7, xm]),
           _as_c(f_src[8, xp]), _as_c(f_src[9, xm]), _as_c(f_src[10, xp]),
           _as_c(f_src[11, xm]), _as_c(f_src[12, xp]), _as_c(f_src[13, xm]),
           _as_c(f_src[14, xp]), _as_c(f_src[15, x]), _as_c(f_src[16, x]), _as_c(f_src[17, x]),
           _as_c(f_src[18, x]))
    dst = (_as_c(f_dst[0, x]), _as_c(f_dst[1, x]), _as_c(f_dst[2, x]), _as_c(f_dst[3, x]),
           _as_c(f_dst[4, x]), _as_c(f_dst[5, x]), _as_c(f_dst[6, x]), _as_c(f_dst[7, x]),
           _as_c(f_dst[8, x]), _as_c(f_dst[9, x]), _as_c(f_dst[10, x]), _as_c(f_dst[11, x]),
           _as_c(f_dst[12, x]), _as_c(f_dst[13, x]), _as_c(f_dst[14, x]), _as_c(f_dst[15, x]),
           _as_c(f_dst[16, x]), _as_c(f_dst[17, x]), _as_c(f_dst[18, x]))
    return src, dst


@numba.njit(inline="always", cache=True, error_model="numpy")
def _plane_node(s, d, y, ym, yp, z, lam_e, lam_o, gx, gy, gz, se, so, forced):
    """Node ``(y, z)`` of one x plane: ``s[q]`` is the plane ``f_src[q, x - c_qx]`` with halos.

    ``z`` is the node's index in the row without halo; in the rows with halo it sits at
    ``z + 1``, its neighbours at ``z`` and ``z + 2``.
    """
    zz = z + 1
    zm = z
    zp = z + 2
    n = collide(s[0][y, zz], s[1][y, zz], s[2][y, zz], s[3][ym, zz], s[4][yp, zz], s[5][y, zm],
                s[6][y, zp], s[7][ym, zz], s[8][yp, zz], s[9][yp, zz], s[10][ym, zz],
                s[11][y, zm], s[12][y, zp], s[13][y, zp], s[14][y, zm], s[15][ym, zm],
                s[16][yp, zp], s[17][ym, zp], s[18][yp, zm], lam_e, lam_o, gx, gy, gz, se, so,
                forced)
    d[0][y, zz] = n[0]
    d[1][y, zz] = n[1]
    d[2][y, zz] = n[2]
    d[3][y, zz] = n[3]
    d[4][y, zz] = n[4]
    d[5][y, zz] = n[5]
    d[6][y, zz] = n[6]
    d[7][y, zz] = n[7]
    d[8][y, zz] = n[8]
    d[9][y, zz] = n[9]
    d[10][y, zz] = n[10]
    d[11][y, zz] = n[11]
    d[12][y, zz] = n[12]
    d[13][y, zz] = n[13]
    d[14][y, zz] = n[14]
    d[15][y, zz] = n[15]
    d[16][y, zz] = n[16]
    d[17][y, zz] = n[17]
    d[18][y, zz] = n[18]


@numba.njit(inline="always", cache=True)
def _low_halo(r, y, nz):
    """Row ``y`` of a plane with halos: the element before the row gets the row's last node."""
    r[y, 0] = r[y, nz]


@numba.njit(inline="always", cache=True)
def _high_halo(r, y, nz):
    """Row ``y`` of a plane with halos: the element after the row gets the row's first node."""
    r[y, nz + 1] = r[y, 1]


@numba.njit(inline="always", cache=True)
def _fill_halos(s, y, ym, yp, nz):
    """The periodic halo elements of the ten source rows that destination row ``y`` reads at z - 1
    (``c_qz = +1``: directions 5, 11, 14, 15, 18) or z + 1 (``c_qz = -1``: 6, 12, 13, 16, 17).

    Each source row is read by exactly one destination row (row ``y - c_qy`` of plane
    ``x - c_qx`` by row ``y`` of plane ``x``), so the thread that handles that row is the only
    one that writes or reads these halos in a sweep.
    """
    _low_halo(s[5], y, nz)
    _low_halo(s[11], y, nz)
    _low_halo(s[14], y, nz)
    _low_halo(s[15], ym, nz)
    _low_halo(s[18], yp, nz)
    _high_halo(s[6], y, nz)
    _high_halo(s[12], y, nz)
    _high_halo(s[13], y, nz)
    _high_halo(s[16], yp, nz)
    _high_halo(s[17], ym, nz)


@numba.njit(inline="always", cache=True, error_model="numpy")
def _row(s, d, solid, y, ym, yp, z0, z1, lam_e, lam_o, gx, gy, gz, se, so, masked, forced):
    """Nodes ``z0 <= z < z1`` of row ``y``: the loop LLVM vectorises."""
    for z in range(z0, z1):
        if masked and solid[y, z]:
            continue
        _plane_node(s, d, y, ym, yp, z, lam_e, lam_o, gx, gy, gz, se, so, forced)


@numba.njit(inline="always", cache=True, error_model="numpy")
def _plane_body(s, d, solid, lam_e, lam_o, gx, gy, gz, chunk, masked, forced):
    """One x plane: per row, the halos, then the nodes in whole ``chunk``s and one last chunk.

    The last chunk overlaps the ones before it, so that every node goes through the vectorised
    loop (a node computed twice gets the same values: ``f_dst`` is not read).
    """
    se = 1.0 - 0.5 * lam_e
    so = 1.0 - 0.5 * lam_o
    ny = d[0].shape[0]
    nz = d[0].shape[1] - 2
    whole = nz - nz % chunk if nz >= chunk else nz
    for y in range(ny):
        yp = y + 1 if y + 1 < ny else 0
        ym = y - 1 if y > 0 else ny - 1
        _fill_halos(s, y, ym, yp, nz)
        _row(s, d, solid, y, ym, yp, 0, whole, lam_e, lam_o, gx, gy, gz, se, so, masked,
             forced)
        if whole < nz:
            _row(s, d, solid, y, ym, yp, nz - chunk, nz, lam_e, lam_o, gx, gy, gz, se, so,
                 masked, forced)


@numba.njit(cache=True, error_model="numpy", pipeline_class=_NoAliasCompiler)
def _plane_plain(s, d, solid, lam_e, lam_o, chunk):
    _plane_body(s, d, solid, lam_e, lam_o, 0.0, 0.0, 0.0, chunk, False, False)


@numba.njit(cache=True, error_model="numpy", pipeline_class=_NoAliasCompiler)
def _plane_masked(s, d, solid, lam_e, lam_o, chunk):
    _plane_body(s, d, solid, lam_e, lam_o, 0.0, 0.0, 0.0, chunk, True, False)


@numba.njit(cache=True, error_model="numpy", pipeline_class=_NoAliasCompiler)
def _plane_forced(s, d, solid, lam_e, lam_o, gx, gy, gz, chunk):
    _plane_body(s, d, solid, lam_e, lam_o, gx, gy, gz, chunk, True, True)


def _chunk(f: np.ndarray) -> int:
    """Nodes per vector of 32 bytes (4 in float64, 8 in float32): the z loop's step."""
    return 32 // f.itemsize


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


def _check_pair(f_src: np.ndarray, f_dst: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The plane kernels' contract: two distinct arrays of one shape made by :func:`padded_like`.

    Returns their rows with halos (:func:`_rows`).
    """
    if f_src.shape != f_dst.shape or f_src.dtype != f_dst.dtype or f_src.ndim != 4:
        raise ValueError(f"f_src {f_src.shape} {f_src.dtype} and f_dst {f_dst.shape} "
                         f"{f_dst.dtype} must be (19, nx, ny, nz) arrays of one dtype")
    if np.may_share_memory(f_src, f_dst):
        raise ValueError("f_src and f_dst must be distinct arrays")
    rows = (_rows(f_src), _rows(f_dst))
    if rows[0] is None or rows[1] is None:
        raise ValueError("f_src and f_dst must be population arrays made by "
                         f"kernels_cpu.padded_like (rows with halos), strides {f_src.strides} "
                         f"and {f_dst.strides}")
    return rows


@numba.njit(parallel=True, cache=True)
def _stream_collide(f_src, f_dst, lam_e, lam_o, chunk):
    for x in prange(f_src.shape[1]):
        s, d = _planes(f_src, f_dst, x, f_src.shape[1])
        _plane_plain(s, d, d[0], lam_e, lam_o, chunk)


@numba.njit(parallel=True, cache=True)
def _stream_collide_masked(f_src, f_dst, lam_e, lam_o, solid, chunk):
    for x in prange(f_src.shape[1]):
        s, d = _planes(f_src, f_dst, x, f_src.shape[1])
        _plane_masked(s, d, solid[x], lam_e, lam_o, chunk)


@numba.njit(parallel=True, cache=True)
def _stream_collide_forced(f_src, f_dst, lam_e, lam_o, gx, gy, gz, solid, chunk):
    for x in prange(f_src.shape[1]):
        s, d = _planes(f_src, f_dst, x, f_src.shape[1])
        _plane_forced(s, d, solid[x], lam_e, lam_o, gx, gy, gz, chunk)


def stream_collide(f_src: np.ndarray, f_dst: np.ndarray, lam_e: float, lam_o: float) -> None:
    """Pull-stream and TRT-collide every node, no force (the fluid-only kernel)."""
    src, dst = _check_pair(f_src, f_dst)
    _stream_collide(src, dst, lam_e, lam_o, _chunk(f_src))


def stream_collide_masked(f_src: np.ndarray, f_dst: np.ndarray, lam_e: float, lam_o: float,
                          solid: np.ndarray) -> None:
    """Pull-stream and TRT-collide the fluid nodes (``solid == 0``), no force."""
    src, dst = _check_pair(f_src, f_dst)
    _stream_collide_masked(src, dst, lam_e, lam_o, np.ascontiguousarray(solid), _chunk(f_src))


def stream_collide_forced(f_src: np.ndarray, f_dst: np.ndarray, lam_e: float, lam_o: float,
                          gx: float, gy: float, gz: float, solid: np.ndarray) -> None:
    """Pull-stream and TRT-collide the fluid nodes with body force density ``(gx, gy, gz)``."""
    src, dst = _check_pair(f_src, f_dst)
    _stream_collide_forced(src, dst, lam_e, lam_o, float(gx), float(gy), float(gz),
                           np.ascontiguousarray(solid), _chunk(f_src))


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
    """Set ``f[:, x, y, z] = f^eq(rho, u)`` for uniform ``rho, u`` (lattice units)."""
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


@numba.njit(parallel=True, cache=True)
def shift_velocity(f, solid, dux, duy, duz):
    """Add ``du`` to the velocity of every fluid node, keeping its density.

    ``f_q += 3 w_q rho (c_q . du)`` with ``rho = sum_q f_q`` of the node: the node's mass is
    unchanged (``sum_q w_q c_q = 0``) and its momentum changes by exactly ``rho du``
    (``sum_q 3 w_q c_q c_q = I``), so the fluid momentum changes by ``M_fluid du``. Used by the
    drift removal (the paper's flux renormalisation); lattice units.
    """
    nx, ny, nz = f.shape[1], f.shape[2], f.shape[3]
    for x in prange(nx):
        for y in range(ny):
            for z in range(nz):
                if solid[x, y, z]:
                    continue
                rho = 0.0
                for q in range(19):
                    rho += np.float64(f[q, x, y, z])
                for q in range(1, 19):
                    cu = VELOCITIES[q, 0] * dux + VELOCITIES[q, 1] * duy + VELOCITIES[q, 2] * duz
                    f[q, x, y, z] += 3.0 * WEIGHTS[q] * rho * cu


@numba.njit(parallel=True, cache=True)
def fluid_totals(f, solid, use_mask):
    """Totals over fluid nodes: ``(mass, jx, jy, jz, n_fluid)`` with ``j = sum_q f_q c_q``.

    ``f`` holds post-collision populations, whose moments equal those after streaming (the
    collision conserves mass and momentum at every node when no force acts).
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
