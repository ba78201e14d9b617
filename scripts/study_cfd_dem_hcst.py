"""The CFD-DEM gas-solid HCS against the HCSt closed forms, with and without the pressure force.

The acceptance case of docs/cfd_dem.md: phi 0.2, e 0.9, Re_T0 5, L* 8 (196 spheres), to t* 20,
the shared initial states of study seed 11, replicates 0..n-1. For each setting (the paper's
mean drag alone or the thermal drag ``wylie``; the pressure-gradient force on or off) it prints
the replicate-mean T/T0 over the GTSH closed form (``hcsflow.kinetic.hcst.temperature_ratio``) and
over the HCSt with the method's own mean-drag closure (thermal drag ``(1-phi) F(phi, 0)``, no
``K``) at t* = 2, 5, 10, 20, with the standard error of the mean at t* = 20, as Markdown.

Usage: ``python scripts/study_cfd_dem_hcst.py [--replicates 8] [--wylie-replicates 24]``
(about 3 minutes on 2 cores).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from hcsflow.backends import BACKENDS
from hcsflow.case import RunCase
from hcsflow.initial import initial_state_dataset, write_initial_state
from hcsflow.kinetic import hcst
from hcsflow.output import read_run

PHI, E, RE, BOX, T_END, SEED = 0.2, 0.9, 5.0, 8.0, 20.0, 11
TIMES = (2.0, 5.0, 10.0, 20.0)


def mean_drag_hcst(t: np.ndarray) -> np.ndarray:
    """HCSt with the CFD-DEM's own closure: thermal drag = mean drag (1-phi) F(phi, 0), no K."""
    a = hcst.haff_coefficient(PHI, E)
    b = 36.0 * (1.0 - PHI) * hcst.beetstra_drag(PHI, 0.0) / (1000.0 * RE)
    return (1.0 + (1.0 + a / b) * np.expm1(0.5 * b * t)) ** -2


def _run(work: Path, k: int, thermal_drag: str, pressure_force: bool) -> np.ndarray:
    """One run in its own process (netCDF is not thread-safe); T/T0 at TIMES."""
    initial = work / f"initial{k}.nc"
    out = work / f"{thermal_drag}_{pressure_force}_{k}.nc"
    backend = BACKENDS["cfd_dem"]
    # the kernel and grid the study of docs/cfd_dem.md ran with (the thermal drag needs trilinear)
    settings = backend.settings_type(thermal_drag=thermal_drag, pressure_force=pressure_force,
                                     kernel="trilinear", cell_size=2.0)
    backend.run(RunCase(PHI, E, RE, BOX, T_END, seed=SEED, replicate=k), settings, initial, out)
    return read_run(out)["T_ratio"].interp(t_star=list(TIMES)).values


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--replicates", type=int, default=8)
    p.add_argument("--wylie-replicates", type=int, default=24)
    args = p.parse_args(argv)
    settings = [("none", True, args.replicates), ("none", False, args.replicates),
                ("wylie", True, args.wylie_replicates), ("wylie", False, args.replicates)]
    t = np.array(TIMES)
    gtsh = hcst.temperature_ratio(t, PHI, E, RE)
    own = mean_drag_hcst(t)
    lines = ["| thermal drag | pressure force | replicates | over GTSH at t* 2, 5, 10, 20 | "
             "over the mean-drag HCSt at t* 2, 5, 10, 20 | s.e. at t* 20 |", "|---" * 6 + "|"]
    with tempfile.TemporaryDirectory() as tmp, ProcessPoolExecutor(max_workers=2) as pool:
        for k in range(max(n for *_, n in settings)):
            write_initial_state(initial_state_dataset(PHI, BOX, SEED, k),
                                Path(tmp) / f"initial{k}.nc")
        for thermal_drag, pressure_force, n in settings:
            temps = np.array(list(pool.map(_run, [Path(tmp)] * n, range(n), [thermal_drag] * n,
                                           [pressure_force] * n)))
            mean = temps.mean(axis=0)
            se = temps[:, -1].std(ddof=1) / np.sqrt(n) / gtsh[-1]
            over_gtsh = ", ".join(f"{100 * (m / g - 1):+.1f}%" for m, g in zip(mean, gtsh,
                                                                             strict=True))
            over_own = ", ".join(f"{100 * (m / o - 1):+.1f}%" for m, o in zip(mean, own,
                                                                            strict=True))
            lines.append(f"| {thermal_drag} | {'on' if pressure_force else 'off'} | {n} | "
                         f"{over_gtsh} | {over_own} | {100 * se:.1f} points |")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
