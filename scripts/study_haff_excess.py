"""Where does the granular CFD-DEM run's excess over Haff's law come from?

The granular HCS of the DEM cools more slowly than Haff's law (T/T0 runs 3-7% above it by
t* = 10-20 at phi = 0.2, e = 0.9). Three candidate causes, each measured here:

1. **Soft contacts**: a contact lasts dt_coll = tau_coll(0)/coll_fraction, during which the pair
   is not in free flight, and the spring lets spheres overlap. Run with coll_fraction = 10 (the
   paper), 20 and 40: if the excess is from softness it falls roughly in proportion to
   1/coll_fraction.
2. **Initial structure**: random sequential addition (RSA) has a lower contact value g(1) than
   the equilibrium hard-sphere fluid that Carnahan-Starling describes. Measured directly on the
   RSA states, and tested by starting from an equilibrated structure (an elastic run of t* = 5
   from the RSA state, then fresh Maxwellian velocities with T = 1).
3. What is left (velocity correlations beyond Enskog's molecular chaos, the developing a2) is the
   remainder with stiff springs and an equilibrated start.

Usage: ``python scripts/study_haff_excess.py [--box-length 16] [--replicates 3] [--out FILE.md]``
(about 5 minutes on 2 cores). Prints a Markdown report.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import xarray as xr
from scipy.spatial import cKDTree

from hcsflow.backends.cfd_dem.solver import CFDDEMCase, CFDDEMSettings, RunSpec
from hcsflow.backends.cfd_dem.supervisor import supervise
from hcsflow.initial import initial_state_dataset, write_initial_state
from hcsflow.kinetic import hcst
from hcsflow.output import read_run

PHI, E = 0.2, 0.9
TIMES = (2.0, 5.0, 10.0, 20.0)


def contact_value(positions: np.ndarray, box: float, width: float = 0.02) -> float:
    """g(r) at contact, from the pair count in [1, 1 + width) extrapolated linearly to r = 1."""
    tree = cKDTree(positions, boxsize=box)
    n = positions.shape[0]
    rho = n / box**3
    edges = np.array([1.0, 1.0 + width, 1.0 + 2 * width])
    counts = np.array([tree.count_neighbors(tree, r) for r in edges]) - n  # ordered pairs
    shells = 4.0 / 3.0 * np.pi * np.diff(edges**3)
    g = np.diff(counts) / (n * rho * shells)
    return float(2 * g[0] - g[1])


def _run(tmp: Path, name: str, initial: Path, restitution: float, t_end: float,
         coll_fraction: float, box: float, snapshot: float = 0.0) -> Path:
    case = CFDDEMCase(phi=PHI, restitution=restitution, re_t0=5.0, box_length=box, t_end=t_end,
                      granular=True)
    settings = CFDDEMSettings(coll_fraction=coll_fraction, snapshot_interval=snapshot)
    spec = RunSpec(case=case, settings=settings, out=str(tmp / f"{name}.nc"),
                   work_dir=str(tmp / f"{name}.work"), initial=str(initial))
    with open(tmp / f"{name}.log", "w") as log:
        supervise(spec, stream=log)
    return Path(spec.out)


def _excess(path: Path) -> np.ndarray:
    ds = read_run(path)
    t = ds.t_star.values
    ratio = ds.T_ratio.values / hcst.haff_temperature_ratio(t, PHI, E)
    return np.interp(TIMES, t, ratio) - 1.0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--box-length", type=float, default=16.0)
    p.add_argument("--replicates", type=int, default=3)
    p.add_argument("--out", type=Path)
    args = p.parse_args(argv)
    box, reps = args.box_length, args.replicates
    lines = [f"Granular HCS, phi = {PHI}, e = {E}, L* = {box:g}, {reps} replicates "
             f"(mean +- standard error of T/T_Haff - 1)", ""]
    with tempfile.TemporaryDirectory() as tmpdir, ThreadPoolExecutor(2) as pool:
        tmp = Path(tmpdir)

        def rsa_states(size: float) -> tuple[list[Path], list[float]]:
            paths, g = [], []
            for k in range(reps):
                ds = initial_state_dataset(PHI, size, 7, k)
                path = tmp / f"rsa_L{size:g}_{k}.nc"
                write_initial_state(ds, path)
                paths.append(path)
                g.append(contact_value(ds["position"].values, size))
            return paths, g

        def equilibrated_states(rsa: list[Path], cf: float) -> tuple[list[Path], list[float]]:
            """Elastic collisions for t* = 5 with the same springs as the run that follows
            (overlaps of softer springs would release energy into stiffer ones), then fresh
            Maxwellian velocities with T = 1."""
            runs = list(pool.map(lambda k: _run(tmp, f"elastic{cf:g}_{k}", rsa[k], 1.0, 5.0, cf,
                                                box, snapshot=5.0), range(reps)))
            paths, g = [], []
            for k, run in enumerate(runs):
                snaps = xr.open_dataset(run.with_name(run.stem + "_snapshots.nc"))
                pos = snaps["position"].values[-1]
                ds = initial_state_dataset(PHI, box, 7, k)
                ds["position"].values[...] = pos
                path = tmp / f"eq{cf:g}_{k}.nc"
                write_initial_state(ds, path)
                paths.append(path)
                g.append(contact_value(pos, box))
            return paths, g

        rsa, g_rsa = rsa_states(box)
        eq40, g_eq = equilibrated_states(rsa, 40.0)
        small_box = 10.0
        rsa_small, _ = rsa_states(small_box)
        chi = hcst.chi(PHI)
        lines += ["| initial structure | g(1) measured | Carnahan-Starling chi |", "|---|---|---|",
                  f"| random sequential addition | {np.mean(g_rsa):.3f} +- "
                  f"{np.std(g_rsa) / np.sqrt(reps):.3f} | {chi:.3f} |",
                  f"| after t* = 5 of elastic collisions | {np.mean(g_eq):.3f} +- "
                  f"{np.std(g_eq) / np.sqrt(reps):.3f} | {chi:.3f} |", ""]
        cases = [("RSA", rsa, cf, box) for cf in (10.0, 20.0, 40.0)]
        cases += [("equilibrated", eq40, 40.0, box), ("RSA", rsa_small, 40.0, small_box)]
        header = ("| start | coll_fraction | L* | "
                  + " | ".join(f"t* = {t:g}" for t in TIMES) + " |")
        lines += [header, "|---|---|---|" + "---|" * len(TIMES)]
        for label, inits, cf, size in cases:
            jobs = [pool.submit(_run, tmp, f"{label}{cf:g}_L{size:g}_{k}", inits[k], E, 20.0, cf,
                                size) for k in range(reps)]
            ex = np.array([_excess(j.result()) for j in jobs])
            mean, err = ex.mean(axis=0), ex.std(axis=0) / np.sqrt(reps)
            cells = " | ".join(f"{100 * m:+.1f}% +- {100 * s:.1f}" for m, s in zip(mean, err,
                                                                                  strict=True))
            lines.append(f"| {label} | {cf:g} | {size:g} | {cells} |")
            print(lines[-1], file=sys.stderr, flush=True)
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        args.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
