"""Benchmark of the CFD-DEM coupling: particle-steps per second and the coupling overhead.

Runs, in this one job, a granular (LIGGGHTS alone) and a gas-coupled run of the same initial
state (phi, L*), and reports:

- particle-steps per second of LIGGGHTS alone and of the coupled run (whole loop);
- the coupling overhead: time in the gas solve and the exchange (extract, drag, pressure-gradient
  force, write back, stale-force correction) as a fraction of the time inside LIGGGHTS' run
  commands, measured in the coupled run (target at default settings: 25% or less at L* = 20,
  phi = 0.3), with the pressure-gradient force on (the default) and off.

Each run is repeated ``--repeat`` times, alternating, and the best (smallest) time of each
quantity is kept: on a shared machine the best of several is the least disturbed.

With ``--ranks 1 2``, instead: the coupled run on each number of MPI ranks (LIGGGHTS'
domain decomposition, the gas solved on rank 0's grid and shared), alternating, best wall time
of each, and the speed-up against one rank on the same case.

Usage: ``python scripts/bench_cfd_dem.py [--phi 0.3] [--box-length 20] [--t-end 2]
[--thermal-drag none|wylie] [--kernel trilinear] [--cell-size 2] [--ranks 1 2] [--json]``
(trilinear on cells of 2 d: the kernel and grid of BENCHMARKS.md's rows).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

from hcsflow.backends.cfd_dem.solver import CFDDEMCase, CFDDEMSettings, RunSpec
from hcsflow.backends.cfd_dem.supervisor import supervise
from hcsflow.initial import initial_state_dataset, write_initial_state
from hcsflow.output import read_run


def _one(tmp: Path, name: str, case: CFDDEMCase, settings: CFDDEMSettings, initial: Path,
         n_procs: int = 1):
    spec = RunSpec(case=case, settings=settings, out=str(tmp / f"{name}.nc"),
                   work_dir=str(tmp / f"{name}.work"), initial=str(initial), n_procs=n_procs)
    with open(tmp / f"{name}.log", "w") as log:
        supervise(spec, stream=log)
    return read_run(spec.out).attrs


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--phi", type=float, default=0.3)
    p.add_argument("--box-length", type=float, default=20.0)
    p.add_argument("--t-end", type=float, default=2.0)
    p.add_argument("--re-t0", type=float, default=5.0)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--thermal-drag", default="none", choices=("none", "wylie"))
    p.add_argument("--kernel", default="trilinear", choices=("trilinear", "gaussian", "cell"),
                   help="particle-gas kernel (trilinear: the BENCHMARKS.md rows)")
    p.add_argument("--cell-size", type=float, default=2.0, help="gas cells in d (2: BENCHMARKS.md)")
    p.add_argument("--ranks", type=int, nargs="+", default=None)
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    settings = CFDDEMSettings(thermal_drag=args.thermal_drag, kernel=args.kernel,
                              cell_size=args.cell_size)
    if args.ranks:
        return _ranks(args, settings)
    variants = {"dem_alone": (True, settings), "coupled": (False, settings),
                "coupled_no_pressure_force": (False, settings.replace(pressure_force=False))}
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        initial = tmp / "initial.nc"
        write_initial_state(initial_state_dataset(args.phi, args.box_length, 1), initial)
        results: dict[str, list] = {name: [] for name in variants}
        for k in range(args.repeat):
            for name, (granular, run_settings) in variants.items():
                case = CFDDEMCase(phi=args.phi, restitution=0.9, re_t0=args.re_t0,
                                  box_length=args.box_length, t_end=args.t_end,
                                  granular=granular)
                results[name].append(_one(tmp, f"{name}{k}", case, run_settings, initial))
    best = {}
    for name, runs in results.items():
        best[name] = dict(runs[0])
        for key in ("time_dem_seconds", "time_coupling_seconds"):
            best[name][key] = min(float(r[key]) for r in runs)
    alone, coupled = best["dem_alone"], best["coupled"]
    no_pressure = best["coupled_no_pressure_force"]
    out = {
        "phi": args.phi, "box_length": args.box_length, "t_end": args.t_end,
        "repeat": args.repeat,
        "n_particles": int(coupled["n_particles"]), "gas_cells": int(coupled["gas_cells"]),
        "dem_substeps": settings.dem_substeps, "thermal_drag": settings.thermal_drag,
        "kernel": settings.kernel, "cell_size": settings.cell_size,
        "particle_steps_per_s_dem_alone": alone["dem_particle_steps"] / alone["time_dem_seconds"],
        "particle_steps_per_s_coupled": coupled["dem_particle_steps"]
        / (coupled["time_dem_seconds"] + coupled["time_coupling_seconds"]),
        "dem_seconds_coupled": coupled["time_dem_seconds"],
        "coupling_seconds": coupled["time_coupling_seconds"],
        "coupling_overhead": coupled["time_coupling_seconds"] / coupled["time_dem_seconds"],
        "coupling_overhead_no_pressure_force": no_pressure["time_coupling_seconds"]
        / no_pressure["time_dem_seconds"],
        "coupled_vs_alone_dem_time": coupled["time_dem_seconds"] / alone["time_dem_seconds"],
    }
    if args.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k:34s} {v:.6g}" if isinstance(v, float) else f"{k:34s} {v}")
    return 0


def _ranks(args: argparse.Namespace, settings: CFDDEMSettings) -> int:
    """The coupled run on each number of ranks: best wall time and speed-up against one rank."""
    case = CFDDEMCase(phi=args.phi, restitution=0.9, re_t0=args.re_t0,
                      box_length=args.box_length, t_end=args.t_end)
    walls: dict[int, list[float]] = {n: [] for n in args.ranks}
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        initial = tmp / "initial.nc"
        write_initial_state(initial_state_dataset(args.phi, args.box_length, 1), initial)
        for k in range(args.repeat):
            for n in args.ranks:
                attrs = _one(tmp, f"np{n}_{k}", case, settings, initial, n_procs=n)
                walls[n].append(float(attrs["wall_seconds"]))
    best = {n: min(w) for n, w in walls.items()}
    serial = best.get(1)
    out = {"phi": args.phi, "box_length": args.box_length, "t_end": args.t_end,
           "repeat": args.repeat, "wall_seconds": walls, "best_wall_seconds": best,
           "speedup_vs_one_rank": {n: serial / b for n, b in best.items()} if serial else None}
    print(json.dumps(out) if args.json else json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
