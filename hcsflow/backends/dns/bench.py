"""Throughput of the lattice in million lattice-node updates per second (MLUPS).

``bench_lbm(size, dtype)`` times the fluid-only kernel (fused pull-stream + TRT collision, no
solid mask) on a ``size^3`` periodic box; with ``with_particles`` it times the full DNS step
(links, bounce-back, masked stream-collide, lubrication, collisions, refill) with spheres of
``resolution`` nodes per diameter at solids fraction ``phi`` (the shared random initial state),
and reports the cost of the coupling relative to the fluid-only kernel in the same call.
``bench_coupled(phi, box_length, resolution)`` is the coupled step at a DNS case's own sizes
(``box_length`` diameters of ``resolution`` nodes): both rates and their ratio from one process.
MLUPS counts every node of the box (solid ones included) per time step. Memory traffic of the
fluid kernel: 2 x 19 populations per node, 304 bytes (float64) or 152 bytes (float32).
"""

from __future__ import annotations

import math
import os
import time
from typing import Any

import numpy as np

from hcsflow.backends.dns import lattice

BYTES_PER_UPDATE = {"float64": 2 * 19 * 8, "float32": 2 * 19 * 4}


def _time_steps(step, sync, steps: int, repeats: int = 3) -> float:
    """Best wall time of ``steps`` calls of ``step`` over ``repeats`` tries (after a warm-up)."""
    step()
    sync()
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(steps):
            step()
        sync()
        best = min(best, time.perf_counter() - t0)
    return best


def fluid_mlups(size: int, dtype: str = "float64", device: str = "cpu", steps: int = 20,
                repeats: int = 3) -> float:
    """MLUPS of the fluid-only kernel on a ``size^3`` periodic box (best of ``repeats``)."""
    from hcsflow.backends.dns.solver import make_ops

    if not isinstance(size, (int, np.integer)) or not 4 <= size <= 1024:
        raise ValueError(f"size = {size!r} must be an integer in [4, 1024]")
    if dtype not in BYTES_PER_UPDATE:
        raise ValueError(f"dtype = {dtype!r} must be one of {list(BYTES_PER_UPDATE)}")
    if steps < 1:
        raise ValueError(f"steps = {steps!r} must be >= 1")
    ops = make_ops(device)
    f = ops.to_device(np.empty((19, size, size, size), dtype=dtype))
    ops.fill_equilibrium(f, 1.0, (0.01, 0.0, 0.0))
    lam_e, lam_o = lattice.relaxation_rates(1.0 / 6.0)
    pushed = [True]

    def step() -> None:
        ops.stream_collide(f, lam_e, lam_o, pushed[0])
        pushed[0] = not pushed[0]

    seconds = _time_steps(step, ops.synchronize, steps, repeats)
    return size**3 * steps / seconds / 1e6


def full_step_mlups(size: int, phi: float, resolution: int = 8, dtype: str = "float64",
                    device: str = "cpu", steps: int = 20, repeats: int = 3,
                    seed: int = 1, boundary: str = "bounce_back") -> dict[str, Any]:
    """MLUPS of the full DNS step with spheres at solids fraction ``phi`` (Re_T0 = 5, e = 0.9);
    ``boundary`` as :class:`.solver.Simulation`'s."""
    from hcsflow.backends.dns.solver import Simulation, dns_units
    from hcsflow.placement import random_state

    if size % resolution:
        raise ValueError(f"size = {size} must be a multiple of resolution = {resolution}")
    box_length = size / resolution
    units = dns_units(resolution, box_length, 5.0, 1000.0)
    pos, vel = random_state(phi, box_length, seed)
    sim = Simulation((size,) * 3, pos * resolution, vel * units.velocity_scale,
                     radius=units.radius, nu=units.nu, mass=units.mass, inertia=units.inertia,
                     restitution=0.9, lub_cutoff=units.lub_cutoff,
                     lub_epsilon=units.epsilon * resolution, dtype=dtype, device=device,
                     boundary=boundary)
    seconds = _time_steps(sim.step, sim.ops.synchronize, steps, repeats)
    return {"mlups": size**3 * steps / seconds / 1e6, "n_particles": sim.n_particles,
            "box_length": box_length}


def _check_arguments(phi: float, **integers: tuple[Any, int]) -> None:
    """``phi`` in (0, 0.5) and each ``name=(value, low)`` an integer ``>= low``; a ValueError
    naming the argument otherwise."""
    for name, (value, low) in integers.items():
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ValueError(f"{name} = {value!r} must be an integer >= {low}")
    if not 0.0 < phi < 0.5:
        raise ValueError(f"phi = {phi!r} must be in (0, 0.5)")


def bench_lbm(size: int = 64, dtype: str = "float64", *, device: str = "cpu", steps: int = 20,
              with_particles: bool = False, phi: float = 0.2,
              resolution: int = 8) -> dict[str, Any]:
    """One JSON-ready record: ``mlups`` (fluid-only, or the full step with particles)."""
    import numba

    _check_arguments(phi, size=(size, 4), steps=(steps, 1), resolution=(resolution, 4))
    fluid = fluid_mlups(size, dtype, device, steps)
    out: dict[str, Any] = {
        "kernel": "D3Q19 TRT pull-stream-collide in place (AA pattern)", "size": size,
        "dtype": dtype, "device": device, "steps": steps, "threads": numba.get_num_threads(),
        "cpu_count": os.cpu_count(), "fluid_mlups": fluid,
        "bytes_per_update": BYTES_PER_UPDATE[dtype],
        "effective_bandwidth_gb_s": fluid * BYTES_PER_UPDATE[dtype] / 1e3,
    }
    if with_particles:
        full = full_step_mlups(size, phi, resolution, dtype, device, steps)
        out.update({"mlups": full["mlups"], "with_particles": True, "phi": phi,
                    "resolution": resolution, "n_particles": full["n_particles"],
                    "coupling_cost": fluid / full["mlups"] - 1.0})
    else:
        out.update({"mlups": fluid, "with_particles": False})
    return out


def bench_coupled(phi: float = 0.3, box_length: float = 8.0, resolution: int = 10,
                  dtype: str = "float64", device: str = "cpu", steps: int = 10,
                  repeats: int = 3, boundary: str = "bounce_back") -> dict[str, Any]:
    """The coupled DNS step against the fluid sweep on the same box, in this process.

    The box is ``box_length`` diameters of ``resolution`` nodes per side (``n = L* d`` nodes,
    which must be a whole number); spheres at solids fraction ``phi`` from the shared random
    initial state (Re_T0 5, e 0.9, rho* 1000). ``fluid_mlups``: the fluid-only kernel on that
    box; ``coupled_mlups``: the full step (links and bounce-back, masked stream-collide,
    lubrication, collisions, solid map with refill); ``ratio = coupled/fluid`` (1 would be a
    coupling that costs nothing). Best of ``repeats`` runs of ``steps`` steps each. MLUPS count
    every node of the box, solid ones included. ``boundary``: ``bounce_back`` (the step just
    described) or ``psm`` (:mod:`.psm`: the solid collision blended into the sweep, lubrication,
    collisions and the weights recomputed, no links and no refill).
    """
    import numba

    _check_arguments(phi, resolution=(resolution, 4), steps=(steps, 1), repeats=(repeats, 1))
    size = box_length * resolution
    if not float(box_length) > 0.0 or abs(size - round(size)) > 1e-9 or round(size) < 8:
        raise ValueError(f"box_length = {box_length!r} times resolution = {resolution} must be "
                         "a whole number of nodes, at least 8")
    size = int(round(size))
    fluid = fluid_mlups(size, dtype, device, steps, repeats)
    full = full_step_mlups(size, phi, resolution, dtype, device, steps, repeats,
                           boundary=boundary)
    return {"fluid_mlups": fluid, "coupled_mlups": full["mlups"],
            "ratio": full["mlups"] / fluid, "phi": phi, "box_length": float(box_length),
            "resolution": resolution, "threads": numba.get_num_threads(), "nodes": size**3,
            "n_particles": full["n_particles"], "dtype": dtype, "device": device,
            "steps": steps, "repeats": repeats, "boundary": boundary,
            "ms_per_fluid_step": size**3 / fluid / 1e3,
            "ms_per_coupled_step": size**3 / full["mlups"] / 1e3}
