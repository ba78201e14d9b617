"""The gas-solid homogeneous cooling system by DNS: one run, with progress, checkpoints and resume.

A run starts from the shared initial particle state (``d = 1``, ``T0 = 1``, zero mean velocity;
:mod:`hcsflow.initial`), scaled to lattice units (``x -> x d``, ``v -> v u0``, see
:func:`.solver.dns_units`), with the gas at rest. Every output interval it records ``t*``,
``T/T0`` (``T = (1/3N) sum |V_i - <V>|^2``, ``T0 = u0^2``) and the particle mass and momentum
spectra (:func:`hcsflow.spectra.particle_spectra_dataset`, positions in ``d``, velocities in
``sqrt(T0)``); it writes the run-output contract of :mod:`hcsflow.output`, plus the diagnostics
``fluid_energy_ratio`` (fluid kinetic energy over the particles' initial kinetic energy),
``momentum_error`` (change of fluid + particle momentum + the momentum taken out by drift
removal, over ``N m sqrt(T0)``) and ``n_collisions``. Drift (mean particle and fluid momentum)
is removed every ``drift_interval`` t* (the paper's flux renormalisation); the largest amounts
removed are in the attributes. The spheres' input radius is the one whose hydrodynamic radius is
``d/2`` (``radius_calibration="hydrodynamic"``, :mod:`.radius`) or ``d/2`` itself (``input``);
the attributes ``input_radius`` and ``hydrodynamic_radius`` (in ``d``) record it.

Checkpoints (``checkpoint``: the backend uses ``<out>.ckpt.npz``, :mod:`.backend`; written
atomically at output times once ``checkpoint_every``
wall seconds have passed) hold the full lattice and particle state and the record so far; a run
started again with the same parameters resumes from it bit for bit, and removes it when the
output is written. A NaN or a temperature that is not finite stops the run with
:class:`DivergenceError`.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from hcsflow.backends.dns import lattice
from hcsflow.backends.dns.solver import (
    DEFAULT_EPSILON,
    DEFAULT_LUB_CUTOFF,
    DEFAULT_VELOCITY_SCALE,
    Simulation,
    dns_units,
)
from hcsflow.provenance import fingerprint

N_MODES = 3
"""Spectral modes recorded (``m = 1 .. 3``)."""


class DivergenceError(RuntimeError):
    """The lattice or the particles went non-finite."""


def _spectra(sim: Simulation, resolution: int, u0: float,
             box_length: float) -> dict[str, list[float]]:
    from hcsflow.output import SPECTRUM_VARIABLES
    from hcsflow.spectra import particle_spectra_dataset

    ds = particle_spectra_dataset(sim.positions / resolution, sim.velocities / u0, box_length,
                                  N_MODES)
    return {name: [float(v) for v in ds[name].values] for name in SPECTRUM_VARIABLES}


def run_hcs(
    *,
    phi: float,
    restitution: float,
    re_t0: float,
    box_length: float,
    t_end: float,
    seed: int,
    replicate: int = 0,
    resolution: int = 10,
    rho_star: float = 1000.0,
    device: str = "cpu",
    dtype: str = "float64",
    initial: str | os.PathLike[str] | None = None,
    magic: float = lattice.DEFAULT_MAGIC,
    velocity_scale: float = DEFAULT_VELOCITY_SCALE,
    output_interval: float = 1.0,
    lub_cutoff: float = DEFAULT_LUB_CUTOFF,
    epsilon: float = DEFAULT_EPSILON,
    galilean: bool = True,
    drift_interval: float = 1.0,
    radius_calibration: str = "hydrodynamic",
    boundary: str = "bounce_back",
    checkpoint: str | os.PathLike[str] | None = None,
    checkpoint_every: float = 600.0,
    log: Callable[[str], None] | None = None,
    final_state: str | os.PathLike[str] | None = None,
) -> xr.Dataset:
    """Run the gas-solid HCS to ``t_end`` and return the run Dataset (contract layout).

    Units: ``t_end``, ``output_interval`` in ``t* = t sqrt(T0)/d``; ``box_length`` in ``d``;
    ``epsilon`` (lubrication roughness) in ``d``; ``lub_cutoff`` in lattice units;
    ``velocity_scale`` is ``sqrt(T0)`` in lattice units; ``drift_interval`` (t*, 0 = never)
    is rounded to a whole number of steps. ``radius_calibration`` (``hydrodynamic`` or
    ``input``, :func:`.radius.run_radii`) picks the input radius of the solid map: the one whose
    hydrodynamic radius is ``d/2``, or ``d/2`` itself; spheres collide at distance ``d`` either
    way. ``boundary``: ``bounce_back`` or ``psm`` (:class:`.solver.Simulation`; with ``psm``
    the calibration is computed at the run's ``tau_+``, :func:`.radius.psm_input_radius`).
    ``final_state``: write the last particle state there
    (:mod:`hcsflow.snapshot`). ValueError names a bad argument.
    """
    say = log or (lambda line: print(line, flush=True))
    units = dns_units(resolution, box_length, re_t0, rho_star, velocity_scale=velocity_scale,
                      magic=magic, output_interval=output_interval, lub_cutoff=lub_cutoff,
                      epsilon=epsilon)
    if not 0.0 < restitution <= 1.0:
        raise ValueError(f"restitution = {restitution!r} must be in (0, 1]")
    if not (t_end > 0.0 and math.isfinite(t_end)):
        raise ValueError(f"t_end = {t_end!r} must be a finite number > 0")
    if not (drift_interval >= 0.0 and math.isfinite(drift_interval)):
        raise ValueError(f"drift_interval = {drift_interval!r} must be a finite number >= 0")
    drift_every = (0 if drift_interval == 0.0
                   else max(1, int(round(drift_interval / units.dt_star))))
    n_out = int(math.ceil(t_end / output_interval - 1e-9))
    from hcsflow.backends.dns.radius import run_radii
    from hcsflow.initial import load_state

    if boundary == "psm":  # calibrated at this run's tau (the table is bounce-back's)
        from hcsflow.backends.dns.radius import psm_input_radius

        if radius_calibration == "hydrodynamic":
            cal = psm_input_radius(units.resolution, units.nu, magic)
            a_in, a_h = cal["input_radius"], cal["hydrodynamic_radius"]
        else:
            cal = psm_input_radius(units.resolution, units.nu, magic, max_iter=1)
            a_in, a_h = 0.5, cal["hydrodynamic_radius_at_half_d"]
        radii = {"input_radius": a_in, "hydrodynamic_radius": a_h, "contact_radius": 0.5,
                 "radius_calibration": radius_calibration,
                 "radius_calibration_source": f"psm, computed at tau_+ {cal['tau_plus']:.4g}"}
    else:
        radii = run_radii(units.resolution, radius_calibration)
    positions, velocities, source = load_state(phi, box_length, seed, replicate, initial)
    u0 = units.velocity_scale
    d = units.resolution
    params = {
        "method": "dns", "phi": float(phi), "restitution": float(restitution),
        "re_t0": float(re_t0), "rho_star": float(rho_star), "box_length": float(box_length),
        "seed": int(seed), "replicate": int(replicate), "t_end": float(t_end),
        "resolution": d, "magic": float(magic), "velocity_scale": u0,
        "output_interval": float(output_interval), "lub_cutoff": float(lub_cutoff),
        "epsilon": float(epsilon), "galilean_correction": int(bool(galilean)),
        "drift_interval": float(drift_interval),
        "radius_calibration": radii["radius_calibration"],
        "input_radius": radii["input_radius"],
        "hydrodynamic_radius": radii["hydrodynamic_radius"], "boundary": boundary,
        "dtype": dtype, "device": device, "initial_state": source,
        "n_particles": int(positions.shape[0]),
    }
    key = fingerprint(params)
    sim = Simulation(
        (units.n,) * 3, positions * d, velocities * u0, radius=radii["input_radius"] * d,
        contact_radius=radii["contact_radius"] * d, nu=units.nu,
        magic=magic, mass=units.mass, inertia=units.inertia, restitution=restitution,
        lub_cutoff=units.lub_cutoff, lub_epsilon=units.epsilon * d, galilean=galilean,
        drift_every=drift_every, dtype=dtype, device=device, boundary=boundary,
    )
    t0_lattice = u0 * u0
    e_particles0 = 0.5 * units.mass * float((sim.velocities**2).sum())
    p_scale = sim.n_particles * units.mass * u0
    record: dict[str, list[Any]] = {"t_star": [], "T_ratio": [], "spectra": [],
                                    "fluid_energy_ratio": [], "momentum_error": [],
                                    "n_collisions": []}
    p_initial = sim.total_momentum()

    def observe() -> None:
        f = sim.populations()
        from hcsflow.backends.dns import kernels_cpu

        rho_u = np.empty((4, *sim.shape))
        kernels_cpu.velocity_field(f, sim.solid_host, 0.0, 0.0, 0.0, rho_u)
        fluid_mask = sim.solid_host == 0
        e_fluid = 0.5 * float((rho_u[0] * (rho_u[1:] ** 2).sum(0))[fluid_mask].sum())
        temp = sim.granular_temperature() / t0_lattice
        if not (math.isfinite(temp) and math.isfinite(e_fluid)):
            raise DivergenceError(
                f"DNS diverged at t* = {sim.step_count * units.dt_star:.4g} (step "
                f"{sim.step_count}): T/T0 = {temp}, fluid energy = {e_fluid}; lower "
                f"velocity_scale or check tau_+ = {units.tau_plus:.4g}")
        p_now = sim.total_momentum()
        record["t_star"].append(sim.step_count * units.dt_star)
        record["T_ratio"].append(temp)
        record["spectra"].append(_spectra(sim, d, u0, box_length))
        record["fluid_energy_ratio"].append(e_fluid / e_particles0)
        record["momentum_error"].append(
            float(np.linalg.norm(p_now + sim.removed_momentum - p_initial)) / p_scale)
        record["n_collisions"].append(sim.n_collisions)

    ckpt = Path(checkpoint) if checkpoint is not None else None
    resumed = False
    if ckpt is not None and ckpt.exists():
        with np.load(ckpt, allow_pickle=False) as data:
            if str(data["key"]) != key:
                raise ValueError(f"checkpoint {ckpt} belongs to a run with other parameters; "
                                 "remove it to start afresh")
            sim.load_state({k: data[k] for k in ("f", "positions", "velocities", "omegas",
                                                  "step_count", "n_collisions",
                                                  "removed_momentum", "drift_log", "owner")
                            if k in data})
            saved = json.loads(str(data["record"]))
            p_initial = np.asarray(saved.pop("p_initial"))
            for name in ("t_star", "T_ratio", "fluid_energy_ratio", "momentum_error",
                         "n_collisions"):
                record[name] = saved[name]
            record["spectra"] = saved["spectra"]
        resumed = True
        say(f"resumed from {ckpt.name} at t* = {record['t_star'][-1]:.4g}")
    else:
        observe()

    say(f"dns: N = {sim.n_particles}, grid {units.n}^3, d = {d} nodes, sqrt(T0) = {u0:.5g}, "
        f"Ma_p = {units.mach_particle:.3g}, nu = {units.nu:.4g}, tau+ = {units.tau_plus:.4g} "
        f"(stable range {lattice.TAU_STABLE}: {units.tau_in_stable_range}), "
        f"tau- = {units.tau_minus:.4g}, {units.steps_per_output} steps per output, "
        f"device {device}, {dtype}")
    t_wall = time.perf_counter()
    t_last_ckpt = t_wall
    steps_done = 0
    while len(record["t_star"]) <= n_out:
        sim.run(units.steps_per_output)
        steps_done += units.steps_per_output
        observe()
        now = time.perf_counter()
        rate = steps_done / (now - t_wall)
        left = (n_out + 1 - len(record["t_star"])) * units.steps_per_output / rate
        say(f"t* = {record['t_star'][-1]:.3f} / {t_end:g}  T/T0 = {record['T_ratio'][-1]:.5f}  "
            f"{rate:.1f} steps/s  {left:.0f} s left")
        if ckpt is not None and now - t_last_ckpt >= checkpoint_every:
            _write_checkpoint(ckpt, sim, record, p_initial, key)
            t_last_ckpt = now

    t_star = np.asarray(record["t_star"])
    spectra = {name: np.array([s[name] for s in record["spectra"]])
               for name in record["spectra"][0]}
    attrs = {**params, **{f"lattice_{k}": v for k, v in units.as_dict().items()
                          if k not in ("resolution", "magic", "velocity_scale")},
             "resumed": int(resumed), "steps": sim.step_count,
             "drift_every_steps": drift_every, "drift_removals": len(sim.drift_log),
             "drift_removed_particles_max": max((d[1] for d in sim.drift_log), default=0.0)
             / p_scale,
             "drift_removed_fluid_max": max((d[2] for d in sim.drift_log), default=0.0)
             / p_scale,
             "drift_units": "N m sqrt(T0)", "radius_units": "d",
             "radius_calibration_source": radii["radius_calibration_source"],
             "t_star_units": "d/sqrt(T0)", "fluid": "D3Q19 TRT lattice Boltzmann, periodic",
             "coupling": "link bounce-back, momentum exchange, refill, lubrication, "
                         "hard-sphere collisions"}
    from hcsflow.output import run_dataset

    if final_state is not None:
        from hcsflow.snapshot import particle_state, write_state

        write_state(particle_state(sim.positions / d, sim.velocities / u0, box_length,
                                   float(t_star[-1]), params), final_state)
    ds = run_dataset(t_star, record["T_ratio"], spectra, attrs=attrs)
    ds["fluid_energy_ratio"] = ("t_star", np.asarray(record["fluid_energy_ratio"]),
                                {"units": "1", "long_name": "fluid kinetic energy / initial "
                                 "particle kinetic energy"})
    ds["momentum_error"] = ("t_star", np.asarray(record["momentum_error"]),
                            {"units": "1", "long_name": "|P(t) - P(0)| / (N m sqrt(T0)), fluid "
                             "plus particles, plus the momentum taken out by drift "
                             "removal"})
    ds["n_collisions"] = ("t_star", np.asarray(record["n_collisions"], dtype=np.int64),
                          {"units": "1", "long_name": "collisions since the start"})
    return ds


def _write_checkpoint(path: Path, sim: Simulation, record: dict[str, list[Any]],
                      p_initial: np.ndarray, key: str) -> None:
    from hcsflow._atomic import atomic_path

    saved = {name: record[name] for name in ("t_star", "T_ratio", "fluid_energy_ratio",
                                             "momentum_error", "n_collisions")}
    saved["spectra"] = record["spectra"]
    saved["p_initial"] = p_initial.tolist()
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, key=np.array(key), record=np.array(json.dumps(saved)), **sim.state())
