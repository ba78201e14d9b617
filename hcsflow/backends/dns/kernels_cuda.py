"""Lattice kernels on an NVIDIA GPU (numba.cuda): the in-place TRT step of :mod:`.kernels_cpu`.

The particle coupling on the device is :mod:`.particles_cuda`.
One thread per node, ``z`` fastest, so that neighbouring threads read neighbouring addresses of
``f[q, x, y, z]``. The node updates are the CPU ones (:func:`.kernels_cpu.collide_node_local`
and :func:`.kernels_cpu.stream_collide_node_in_place`, compiled as device functions: one array
streamed in place in the layouts of :mod:`.layout`, solid nodes skipped, Guo forcing split into
TRT parts), so that the two paths give the same numbers to round-off; the test suite
checks this in numba's CUDA simulator (``NUMBA_ENABLE_CUDASIM=1``). Kernels compile on first
launch, not at import.
Importing this module needs a working ``numba.cuda`` (a GPU with its driver, or the simulator).
"""

from __future__ import annotations

import math

import numpy as np
from numba import cuda

from hcsflow.backends.dns.kernels_cpu import (
    collide_node_local,
    shift_node,
    stream_collide_node_in_place,
)
from hcsflow.backends.dns.lattice import OPPOSITE, VELOCITIES, WEIGHTS
from hcsflow.backends.dns.solid_map import _unflatten

THREADS = 128
"""Threads per block of every kernel."""

_CX = tuple(int(v) for v in VELOCITIES[:, 0])
_CY = tuple(int(v) for v in VELOCITIES[:, 1])
_CZ = tuple(int(v) for v in VELOCITIES[:, 2])
_W = tuple(float(v) for v in WEIGHTS)
_OPP = tuple(int(v) for v in OPPOSITE)


def blocks(n: int) -> int:
    """Number of blocks of :data:`THREADS` threads that cover ``n`` work items."""
    return max(1, math.ceil(n / THREADS))


_local_cuda = cuda.jit(device=True, inline=True)(collide_node_local)
"""The local collision of a node (:mod:`.kernels_cpu`), compiled as a device function."""
_push_cuda = cuda.jit(device=True, inline=True)(stream_collide_node_in_place)
"""The in-place streaming step of a node (:mod:`.kernels_cpu`), as a device function."""


@cuda.jit(device=True, inline=True)
def _neighbours(x, y, z, nx, ny, nz):
    """Periodic neighbour indices ``(x-1, x+1, y-1, y+1, z-1, z+1)`` of node ``(x, y, z)``."""
    return (x - 1 if x > 0 else nx - 1, x + 1 if x + 1 < nx else 0,
            y - 1 if y > 0 else ny - 1, y + 1 if y + 1 < ny else 0,
            z - 1 if z > 0 else nz - 1, z + 1 if z + 1 < nz else 0)


@cuda.jit(device=True, inline=True)
def _node_step(f, x, y, z, lam_e, lam_o, gx, gy, gz, se, so, forced, pushed):
    """One step of node ``(x, y, z)`` in place from the layout ``pushed`` (:mod:`.layout`)."""
    if pushed:
        _local_cuda(f, x, y, z, lam_e, lam_o, gx, gy, gz, se, so, forced)
    else:
        nx, ny, nz = f.shape[1], f.shape[2], f.shape[3]
        xm, xp, ym, yp, zm, zp = _neighbours(x, y, z, nx, ny, nz)
        _push_cuda(f, x, y, z, xm, xp, ym, yp, zm, zp, lam_e, lam_o, gx, gy, gz, se, so, forced)


@cuda.jit
def stream_collide(f, lam_e, lam_o, pushed):
    """Stream and TRT-collide every node in place (AA pattern), no force."""
    nx, ny, nz = f.shape[1], f.shape[2], f.shape[3]
    i = cuda.grid(1)
    if i >= nx * ny * nz:
        return
    x, y, z = _unflatten(i, ny, nz)
    _node_step(f, x, y, z, lam_e, lam_o, 0.0, 0.0, 0.0, 0.0, 0.0, False, pushed)


@cuda.jit
def stream_collide_masked(f, lam_e, lam_o, solid, pushed):
    """Stream and TRT-collide the fluid nodes (``solid == 0``) in place, no force."""
    nx, ny, nz = f.shape[1], f.shape[2], f.shape[3]
    i = cuda.grid(1)
    if i >= nx * ny * nz:
        return
    x, y, z = _unflatten(i, ny, nz)
    if solid[x, y, z]:
        return
    _node_step(f, x, y, z, lam_e, lam_o, 0.0, 0.0, 0.0, 0.0, 0.0, False, pushed)


@cuda.jit
def stream_collide_forced(f, lam_e, lam_o, gx, gy, gz, solid, pushed):
    """Stream and TRT-collide the fluid nodes in place with body force density ``g``."""
    nx, ny, nz = f.shape[1], f.shape[2], f.shape[3]
    i = cuda.grid(1)
    if i >= nx * ny * nz:
        return
    x, y, z = _unflatten(i, ny, nz)
    if solid[x, y, z]:
        return
    se = 1.0 - 0.5 * lam_e
    so = 1.0 - 0.5 * lam_o
    _node_step(f, x, y, z, lam_e, lam_o, gx, gy, gz, se, so, True, pushed)


@cuda.jit
def fill_equilibrium(f, rho, ux, uy, uz):
    """Set every node to ``f^eq(rho, u)`` for uniform ``rho, u``."""
    nx, ny, nz = f.shape[1], f.shape[2], f.shape[3]
    i = cuda.grid(1)
    if i >= nx * ny * nz:
        return
    x, y, z = _unflatten(i, ny, nz)
    usq = ux * ux + uy * uy + uz * uz
    for q in range(19):
        cu = _CX[q] * ux + _CY[q] * uy + _CZ[q] * uz
        f[q, x, y, z] = _W[q] * rho * (1.0 + 3.0 * cu + 4.5 * cu * cu - 1.5 * usq)


_shift_node = cuda.jit(device=True, inline=True)(shift_node.py_func)
"""Add ``du`` to the velocity of one node (:func:`.kernels_cpu.shift_node`), on the device."""


@cuda.jit
def shift_velocity(f, solid, dux, duy, duz, pushed):
    """Add ``du`` to the velocity of every fluid node (see :func:`.kernels_cpu.shift_velocity`)."""
    nx, ny, nz = f.shape[1], f.shape[2], f.shape[3]
    i = cuda.grid(1)
    if i >= nx * ny * nz:
        return
    x, y, z = _unflatten(i, ny, nz)
    if solid[x, y, z]:
        return
    _shift_node(f, x, y, z, dux, duy, duz, pushed)


class CudaOps:
    """The lattice operations of :class:`hcsflow.backends.dns.solver.Simulation` on the GPU.

    Populations and the fluid kernels; the coupled step of a :class:`..solver.Simulation` on
    CUDA is :class:`.particles_cuda.DeviceParticles` (spheres, owner map and solid mask on the
    device too).
    """

    name = "cuda"

    def __init__(self) -> None:
        if not cuda.is_available():
            raise RuntimeError("device 'cuda' asked for, but numba.cuda finds no usable GPU")

    def to_device(self, arr: np.ndarray):
        return cuda.to_device(np.ascontiguousarray(arr))

    def to_host(self, arr) -> np.ndarray:
        return arr.copy_to_host()

    def fill_equilibrium(self, f, rho: float, u: tuple[float, float, float]) -> None:
        n = f.shape[1] * f.shape[2] * f.shape[3]
        fill_equilibrium[blocks(n), THREADS](f, rho, u[0], u[1], u[2])

    def stream_collide(self, f, lam_e, lam_o, pushed: bool, solid=None, force=None) -> None:
        """One step of ``f`` in place from the layout ``pushed`` (:mod:`.layout`)."""
        n = f.shape[1] * f.shape[2] * f.shape[3]
        grid = (blocks(n), THREADS)
        pushed = bool(pushed)
        if force is not None:
            if solid is None:
                solid = cuda.to_device(np.zeros(f.shape[1:], np.uint8))
            stream_collide_forced[grid](f, lam_e, lam_o, float(force[0]), float(force[1]),
                                        float(force[2]), solid, pushed)
        elif solid is not None:
            stream_collide_masked[grid](f, lam_e, lam_o, solid, pushed)
        else:
            stream_collide[grid](f, lam_e, lam_o, pushed)

    def shift_velocity(self, f, solid, du: np.ndarray, pushed: bool) -> None:
        n = f.shape[1] * f.shape[2] * f.shape[3]
        shift_velocity[blocks(n), THREADS](f, solid, float(du[0]), float(du[1]), float(du[2]),
                                           bool(pushed))

    def synchronize(self) -> None:
        cuda.synchronize()
