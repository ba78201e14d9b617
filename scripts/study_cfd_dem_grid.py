"""How much do CFD-DEM results depend on the gas grid? A sweep of the cell size.

The paper does not state MFiX-DEM's grid; hcsflow's default cell is ``cfd_dem.cell_size`` d.
This runs the same initial states (the shared states of the default study seed) with cells of
about 1.5, 2, 3 and 4 d at two conditions of the paper, phi 0.1, e 0.9, L* 36 (8911 spheres) and
phi 0.3, e 0.9, L* 16 (2347 spheres), Re_T0 5, to t* = 200, and reports per cell size the
replicate-mean T/T0 at a few times (and its change against the default cell), the onset of the
velocity vortex ``t*_vv`` and of clustering ``t*_c`` of the replicate-mean spectra, and the
replicate-mean ``R1/R2`` and ``P1/P2`` at t* = 200, as a Markdown table.

Runs go to ``--work-dir`` (default ``results/grid_study``) and are kept: run again, it reuses
the finished runs and resumes interrupted ones. Two runs at a time (``--jobs``).

Usage: ``python scripts/study_cfd_dem_grid.py [--replicates 3] [--t-end 200] [--out FILE.md]``
(about 15 minutes on 2 cores with 3 replicates).
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from hcsflow.backends import BACKENDS
from hcsflow.case import RunCase
from hcsflow.criteria import assess
from hcsflow.initial import initial_state_dataset, write_initial_state
from hcsflow.output import read_run

CONDITIONS = ((0.1, 0.9, 36.0), (0.3, 0.9, 16.0))
CELL_SIZES = (1.5, 2.0, 3.0, 4.0)
TIMES = (20.0, 50.0, 100.0, 200.0)
SEED = 2026


def _run(work: Path, phi: float, e: float, box: float, k: int, cell: float,
         t_end: float) -> Path:
    """One run in its own process (netCDF is not thread-safe), skipped if its file exists."""
    out = work / f"phi{phi:g}_L{box:g}_h{cell:g}_rep{k}.nc"
    if out.exists():
        return out
    initial = work / f"initial_phi{phi:g}_L{box:g}_rep{k}.nc"
    backend = BACKENDS["cfd_dem"]
    case = RunCase(phi, e, 5.0, box, t_end, seed=SEED, replicate=k)
    settings = backend.settings_type(cell_size=cell, kernel="trilinear")  # the kernel it studied
    print(f"run phi {phi:g} L* {box:g} cell {cell:g} replicate {k}", flush=True)
    backend.run(case, settings, initial, out)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--replicates", type=int, default=3)
    p.add_argument("--t-end", type=float, default=200.0)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--work-dir", type=Path, default=Path("results/grid_study"))
    p.add_argument("--out", type=Path, help="write the Markdown table here too")
    args = p.parse_args(argv)
    args.work_dir.mkdir(parents=True, exist_ok=True)
    jobs = [(phi, e, box, k, cell) for phi, e, box in CONDITIONS for cell in CELL_SIZES
            for k in range(args.replicates)]
    for phi, _, box in CONDITIONS:
        for k in range(args.replicates):
            initial = args.work_dir / f"initial_phi{phi:g}_L{box:g}_rep{k}.nc"
            if not initial.exists():
                write_initial_state(initial_state_dataset(phi, box, SEED, k), initial)
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        outs = list(pool.map(_run, [args.work_dir] * len(jobs), *zip(*jobs, strict=True),
                             [args.t_end] * len(jobs)))
    files = dict(zip(jobs, outs, strict=True))
    times = [t for t in TIMES if t <= args.t_end]
    lines = []
    for phi, e, box in CONDITIONS:
        lines += [f"### phi {phi:g}, e {e:g}, Re_T0 5, L* {box:g}, {args.replicates} replicates, "
                  f"t* {args.t_end:g}", "",
                  "| cell (d) | cells per side | " + " | ".join(f"T/T0 at t* {t:g}" for t in times)
                  + " | t*_vv | t*_c | R1/R2 at t_end | P1/P2 at t_end |",
                  "|---" * (6 + len(times)) + "|"]
        runs_of = {cell: [read_run(files[(phi, e, box, k, cell)])
                          for k in range(args.replicates)] for cell in CELL_SIZES}
        temps = {cell: np.mean([r["T_ratio"].interp(t_star=list(times)).values for r in runs],
                               axis=0) for cell, runs in runs_of.items()}
        reference = temps[2.0]
        for cell, runs in runs_of.items():
            row = assess(runs, t_end=args.t_end).sizes.iloc[0]
            shown = [f"{value:.4g}" + ("" if cell == 2.0 else
                                       f" ({100.0 * (value / reference[i] - 1.0):+.1f}%)")
                     for i, value in enumerate(temps[cell])]
            lines.append(f"| {cell:g} | {int(runs[0].attrs['gas_cells'])} | "
                         + " | ".join(shown)
                         + f" | {row['t_vv']:.3g} | {row['t_c']:.3g} | {row['R1R2_t_end']:.3f} "
                         f"| {row['P1P2_t_end']:.3f} |")
        lines.append("")
    text = "\n".join(lines)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
