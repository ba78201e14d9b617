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
over the interior nodes LLVM vectorises (4 float64 or 8 float32 nodes per instruction); the CPU
population arrays are padded in memory (:func:`padded_like`) so that the rows of one z loop do
not evict each other from the caches. docs/dns.md says what limits the kernel. Every kernel is
compiled on first use (``cache=True``), not at import.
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
def trt_pair(fa, fb, w, cu, cg, rho, usq, ug, lam_e, lam_o, se, so, forced):
    """TRT collision of one pair of opposite directions ``(q, qbar)``: returns their new values.

    ``fa``, ``fb`` the pulled populations, ``w`` the weight, ``cu = c_q.u``, ``cg = c_q.g``,
    ``usq = 1 - 1.5 u^2``, ``ug = u.g``: ``f_q^+ = (f_q + f_qbar)/2`` relaxes at ``lam_e`` to
    ``w rho (usq + 4.5 cu^2)``, ``f_q^- = (f_q - f_qbar)/2`` at ``lam_o`` to ``3 w rho cu``; with
    ``forced``, Guo's source split into the same parts. A numba function, so that both the CPU
    node update and its CUDA device compilation call it.
    """
    a = lam_e * (0.5 * (fa + fb) - w * rho * (usq + 4.5 * cu * cu))
    b = lam_o * (0.5 * (fa - fb) - w * rho * 3.0 * cu)
    na = fa - a - b
    nb = fb - a + b
    if forced:
        sp = se * w * (9.0 * cu * cg - 3.0 * ug)
        sm = so * w * 3.0 * cg
        na = na + sp + sm
        nb = nb + sp - sm
    return na, nb


@numba.njit(inline="always", cache=True, error_model="numpy")
def collide(f0, f1, f2, f3, f4, f5, f6, f7, f8, f9, f10, f11, f12, f13, f14, f15, f16, f17, f18,
            lam_e, lam_o, gx, gy, gz, se, so, forced):
    """TRT collision of one node: the 19 pulled populations in, the 19 new ones out (a tuple).

    The one definition of the collision, called by the CPU plane kernels here and, through
    :func:`stream_collide_node`, by the CUDA kernels. Moments ``rho = sum_q f_q``,
    ``j = sum_q f_q c_q``, velocity ``u = j/rho`` (with ``forced``: ``u = (j + g/2)/rho``), then
    :func:`trt_pair` for the nine direction pairs; ``f_0`` relaxes at ``lambda_e`` to
    ``w_0 rho (1 - 1.5 u^2)``. ``forced`` is a constant of each kernel, so that the compiler
    drops the other branch; ``se = 1 - lambda_e/2``, ``so = 1 - lambda_o/2``. Lattice units.
    """
    rho = f0 + f1 + f2 + f3 + f4 + f5 + f6 + f7 + f8
    rho += f9 + f10 + f11 + f12 + f13 + f14 + f15 + f16 + f17 + f18
    jx = f1 + f7 + f9 + f11 + f13 - f2 - f8 - f10 - f12 - f14
    jy = f3 + f7 + f10 + f15 + f17 - f4 - f8 - f9 - f16 - f18
    jz = f5 + f11 + f14 + f15 + f18 - f6 - f12 - f13 - f16 - f17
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
    usq = 1.0 - 1.5 * (ux * ux + uy * uy + uz * uz)
    n0 = f0 - lam_e * (f0 - W0 * rho * usq)
    if forced:
        n0 = n0 - se * W0 * 3.0 * ug
    n1, n2 = trt_pair(f1, f2, W1, ux, gx, rho, usq, ug, lam_e, lam_o, se, so, forced)
    n3, n4 = trt_pair(f3, f4, W1, uy, gy, rho, usq, ug, lam_e, lam_o, se, so, forced)
    n5, n6 = trt_pair(f5, f6, W1, uz, gz, rho, usq, ug, lam_e, lam_o, se, so, forced)
    n7, n8 = trt_pair(f7, f8, W2, ux + uy, gx + gy, rho, usq, ug, lam_e, lam_o, se, so, forced)
    n9, n10 = trt_pair(f9, f10, W2, ux - uy, gx - gy, rho, usq, ug, lam_e, lam_o, se, so, forced)
    n11, n12 = trt_pair(f11, f12, W2, ux + uz, gx + gz, rho, usq, ug, lam_e, lam_o, se, so,
                        forced)
    n13, n14 = trt_pair(f13, f14, W2, ux - uz, gx - gz, rho, usq, ug, lam_e, lam_o, se, so,
                        forced)
    n15, n16 = trt_pair(f15, f16, W2, uy + uz, gy + gz, rho, usq, ug, lam_e, lam_o, se, so,
                        forced)
    n17, n18 = trt_pair(f17, f18, W2, uy - uz, gy - gz, rho, usq, ug, lam_e, lam_o, se, so,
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
# the 19 x 19 pairs of rows and gives up). The node update inside is :func:`collide`.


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

    :func:`padded_like` pads between x planes and between directions, so that ``f[q, x]`` is a
    C-contiguous 2D array while ``f`` itself is not; numba types the plane by its parent's
    layout (``A``), which would keep LLVM from vectorising. Callers guarantee contiguity
    (:func:`_check_pair`).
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
def _plane_node(s, d, y, ym, yp, z, zm, zp, lam_e, lam_o, gx, gy, gz, se, so, forced):
    """Node ``(y, z)`` of one x plane: ``s[q]`` is the plane ``f_src[q, x - c_qx]``."""
    n = collide(s[0][y, z], s[1][y, z], s[2][y, z], s[3][ym, z], s[4][yp, z], s[5][y, zm],
                s[6][y, zp], s[7][ym, z], s[8][yp, z], s[9][yp, z], s[10][ym, z], s[11][y, zm],
                s[12][y, zp], s[13][y, zp], s[14][y, zm], s[15][ym, zm], s[16][yp, zp],
                s[17][ym, zp], s[18][yp, zm], lam_e, lam_o, gx, gy, gz, se, so, forced)
    d[0][y, z] = n[0]
    d[1][y, z] = n[1]
    d[2][y, z] = n[2]
    d[3][y, z] = n[3]
    d[4][y, z] = n[4]
    d[5][y, z] = n[5]
    d[6][y, z] = n[6]
    d[7][y, z] = n[7]
    d[8][y, z] = n[8]
    d[9][y, z] = n[9]
    d[10][y, z] = n[10]
    d[11][y, z] = n[11]
    d[12][y, z] = n[12]
    d[13][y, z] = n[13]
    d[14][y, z] = n[14]
    d[15][y, z] = n[15]
    d[16][y, z] = n[16]
    d[17][y, z] = n[17]
    d[18][y, z] = n[18]


@numba.njit(inline="always", cache=True, error_model="numpy")
def _interior(s, d, solid, y, ym, yp, z0, z1, lam_e, lam_o, gx, gy, gz, se, so, masked, forced):
    """Nodes ``z0 <= z < z1`` of row ``y`` (no wrap-around in z): the loop LLVM vectorises."""
    for z in range(z0, z1):
        if masked and solid[y, z]:
            continue
        _plane_node(s, d, y, ym, yp, z, z - 1, z + 1, lam_e, lam_o, gx, gy, gz, se, so, forced)


@numba.njit(inline="always", cache=True, error_model="numpy")
def _plane_body(s, d, solid, lam_e, lam_o, gx, gy, gz, chunk, masked, forced):
    """One x plane: per row, the interior nodes in whole ``chunk``s, then one last chunk.

    The last chunk overlaps the ones before it, so that every interior node goes through the
    vectorised loop (a node computed twice gets the same values: ``f_dst`` is not read); then
    the two wrap-around nodes ``z = 0`` and ``z = nz - 1``.
    """
    se = 1.0 - 0.5 * lam_e
    so = 1.0 - 0.5 * lam_o
    ny, nz = d[0].shape
    n_in = nz - 2
    whole = n_in - n_in % chunk if n_in >= chunk else n_in
    for y in range(ny):
        yp = y + 1 if y + 1 < ny else 0
        ym = y - 1 if y > 0 else ny - 1
        _interior(s, d, solid, y, ym, yp, 1, 1 + whole, lam_e, lam_o, gx, gy, gz, se, so,
                  masked, forced)
        if whole < n_in:
            _interior(s, d, solid, y, ym, yp, nz - 1 - chunk, nz - 1, lam_e, lam_o, gx, gy, gz,
                      se, so, masked, forced)
        for z in (0, nz - 1):
            if masked and solid[y, z]:
                continue
            zp = z + 1 if z + 1 < nz else 0
            zm = z - 1 if z > 0 else nz - 1
            _plane_node(s, d, y, ym, yp, z, zm, zp, lam_e, lam_o, gx, gy, gz, se, so, forced)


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


def _check_pair(f_src: np.ndarray, f_dst: np.ndarray) -> None:
    """The plane kernels' contract: two distinct arrays of one shape with contiguous planes."""
    if f_src.shape != f_dst.shape or f_src.dtype != f_dst.dtype or f_src.ndim != 4:
        raise ValueError(f"f_src {f_src.shape} {f_src.dtype} and f_dst {f_dst.shape} "
                         f"{f_dst.dtype} must be (19, nx, ny, nz) arrays of one dtype")
    if np.may_share_memory(f_src, f_dst):
        raise ValueError("f_src and f_dst must be distinct arrays")
    for f in (f_src, f_dst):
        nz = f.shape[3]
        if f.strides[3] != f.itemsize or f.strides[2] != nz * f.itemsize:
            raise ValueError(f"the x planes of f must be C-contiguous, strides {f.strides}")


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
    _check_pair(f_src, f_dst)
    _stream_collide(f_src, f_dst, lam_e, lam_o, _chunk(f_src))


def stream_collide_masked(f_src: np.ndarray, f_dst: np.ndarray, lam_e: float, lam_o: float,
                          solid: np.ndarray) -> None:
    """Pull-stream and TRT-collide the fluid nodes (``solid == 0``), no force."""
    _check_pair(f_src, f_dst)
    _stream_collide_masked(f_src, f_dst, lam_e, lam_o, np.ascontiguousarray(solid),
                           _chunk(f_src))


def stream_collide_forced(f_src: np.ndarray, f_dst: np.ndarray, lam_e: float, lam_o: float,
                          gx: float, gy: float, gz: float, solid: np.ndarray) -> None:
    """Pull-stream and TRT-collide the fluid nodes with body force density ``(gx, gy, gz)``."""
    _check_pair(f_src, f_dst)
    _stream_collide_forced(f_src, f_dst, lam_e, lam_o, float(gx), float(gy), float(gz),
                           np.ascontiguousarray(solid), _chunk(f_src))


PLANE_PAD_BYTES = 64
"""Padding after every x plane of a population array (one cache line), see :func:`padded_like`."""

DIRECTION_PAD_BYTES = 192
"""Padding after every direction's block (three cache lines), see :func:`padded_like`."""


def padded_like(f: np.ndarray) -> np.ndarray:
    """An uninitialised population array of ``f``'s shape and dtype, padded in memory.

    In a C-contiguous ``(19, nx, ny, nz)`` array with ``ny nz`` a multiple of 512 (64^3, 80^3,
    ...) the x planes and the direction blocks start at multiples of 4 KiB, so the 38 rows that
    one z loop reads and writes fall into the same few sets of the L1 and L2 caches and evict
    each other. :data:`PLANE_PAD_BYTES` after each plane and :data:`DIRECTION_PAD_BYTES` after
    each direction spread them (64^3, float64: 42 -> 69 MLUPS on one core). Each plane
    ``f[q, x]`` stays C-contiguous; ``f`` itself is not, and numba compiles its kernels for
    that layout.
    """
    q, nx, ny, nz = f.shape
    item = f.itemsize
    plane = ny * nz + PLANE_PAD_BYTES // item
    block = nx * plane + DIRECTION_PAD_BYTES // item
    buf = np.empty((q, block), dtype=f.dtype)
    return buf[:, : nx * plane].reshape(q, nx, plane)[:, :, : ny * nz].reshape(q, nx, ny, nz)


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
