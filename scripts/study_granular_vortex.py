"""The granular vortex size of the DEM against the linear theory (issue 27 step 1a).

From the run files of ``config/study_granular_vortex.yaml`` (LIGGGHTS, the gas off: rho* 1e+12,
Re_T0 1): per (phi, e, L*) the replicate-mean ``P1/P2`` onset ``t*_vv`` (the first time the ratio
of the replicate-mean momentum spectra reaches 1), the DEM's vortex size bracketed by the
largest size that never reaches 1 by t_end and the smallest that does, and the linear theory's
granular vortex size (:func:`hcsflow.kinetic.linear_stability.critical_sizes` at ``theta = 1``:
without gas the scaled problem is steady). Beside them, the growth of the first transverse
momentum shell relative to the temperature, ``g(t) = ln[(P1_trans/T)(t)/(P1_trans/T)(0)]``
(mean over replicates), against the linear theory's ``2 int_0^t s dt'`` (the scaled shear
eigenvalue ``s`` of the box's first wavenumber): equal while the mode is linear and above the
noise.

Usage: ``python scripts/study_granular_vortex.py RESULTS_DIR [--out FILE.md]``.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from hcsflow.criteria import CriteriaOptions
from hcsflow.criteria.series import first_crossing, mean_series
from hcsflow.kinetic import gtsh
from hcsflow.kinetic import linear_stability as ls
from hcsflow.output import open_runs, run_paths

STUDIES = ("gv_phi03_e07", "gv_phi02_e07", "gv_phi02_e08")
GROWTH_TIMES = (5.0, 10.0, 20.0)


def _growth(runs: list, times: tuple[float, ...]) -> list[float]:
    out = []
    for t in times:
        g = []
        for r in runs:
            ts = r["t_star"].values
            j = int(np.argmin(np.abs(ts - t)))
            p1 = r["P_trans"].sel(mode=1).values
            temp = r["T_ratio"].values
            g.append(math.log((p1[j] / temp[j]) / (p1[0] / temp[0])))
        out.append(float(np.mean(g)))
    return out


def collect(results: Path) -> list[dict[str, object]]:
    opt = CriteriaOptions()
    rows: list[dict[str, object]] = []
    for study in STUDIES:
        base = results / "runs" / "cfd_dem" / study
        if not base.exists():
            continue
        for case_dir in sorted(base.iterdir(), key=lambda p: float(p.name.split("_L")[-1])):
            paths, _ = run_paths([case_dir])
            if not paths:
                continue
            runs = open_runs(paths)
            a = runs[0].attrs
            phi, e, box = float(a["phi"]), float(a["restitution"]), float(a["box_length"])
            mean = mean_series(runs, opt)
            ratio = mean.ratios()["vv"]
            t_vv = first_crossing(mean.t, ratio)
            params = gtsh.GtshParameters(e, float(a["rho_star"]), float(a["re_t0"]))
            k = 2.0 * math.pi / box
            tt, cum = ls.integrated_growth(k, max(GROWTH_TIMES), phi, params, n_times=201)
            theory = [float(np.interp(t, tt, 2.0 * cum)) for t in GROWTH_TIMES]
            rows.append({
                "study": study, "phi": phi, "restitution": e, "box_length": box,
                "n_replicates": len(runs), "t_end": float(mean.t[-1]),
                "t_vv": t_vv, "max_P1P2": float(np.max(ratio)),
                "L_vv_theory": ls.critical_sizes(phi, params, theta=1.0)[0],
                "growth": _growth(runs, GROWTH_TIMES), "growth_theory": theory,
            })
    return rows


def markdown(rows: list[dict[str, object]]) -> str:
    times = " / ".join(f"{t:g}" for t in GROWTH_TIMES)
    lines = [f"| phi | e | L* | reps | t*_vv (mean P1/P2 = 1) | largest mean P1/P2 | "
             f"g at t* {times} (DEM) | 2 int s dt (theory) |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        tvv = "never" if not np.isfinite(r["t_vv"]) else f"{r['t_vv']:.1f}"
        g = " / ".join(f"{x:.2f}" for x in r["growth"])
        th = " / ".join(f"{x:.2f}" for x in r["growth_theory"])
        lines.append(f"| {r['phi']:g} | {r['restitution']:g} | {r['box_length']:g} | "
                     f"{r['n_replicates']} | {tvv} | {r['max_P1P2']:.2f} | {g} | {th} |")
    lines.append("")
    lines.append("| phi | e | DEM L*_vv by t_end (stable / unstable sizes) | linear theory L*_vv |")
    lines.append("|---|---|---|---|")
    for key in sorted({(r["phi"], r["restitution"]) for r in rows}, reverse=True):
        mine = [r for r in rows if (r["phi"], r["restitution"]) == key]
        stable = [r["box_length"] for r in mine if not np.isfinite(r["t_vv"])]
        unstable = [r["box_length"] for r in mine if np.isfinite(r["t_vv"])]
        lo = max(stable) if stable else None
        hi = min(unstable) if unstable else None
        bracket = (f"in [{lo:g}, {hi:g}]" if lo is not None and hi is not None
                   else (f"> {lo:g}" if hi is None else f"<= {hi:g}"))
        sizes = (" ".join(f"{x:g}" for x in stable) + " / "
                 + " ".join(f"{x:g}" for x in unstable))
        lines.append(f"| {key[0]:g} | {key[1]:g} | {bracket} ({sizes}) | "
                     f"{mine[0]['L_vv_theory']:.2f} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path, help="the workflow's results/ directory")
    ap.add_argument("--out", type=Path, help="write the markdown tables here")
    args = ap.parse_args(argv)
    rows = collect(args.results)
    if not rows:
        print(f"no gv_* runs under {args.results / 'runs' / 'cfd_dem'}; run "
              "config/study_granular_vortex.yaml first", file=sys.stderr)
        return 1
    text = markdown(rows)
    if args.out:
        args.out.write_text(text)
    print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
