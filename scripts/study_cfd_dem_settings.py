"""Which CFD-DEM setting moves the clustering at the paper's CFD-DEM point? One table, one row a
setting, from the run files of ``config/study_cfd_dem_settings.yaml`` (phi 0.1, e 0.9,
Re_T0 5, L* 36, 10 replicates to t* 500, one setting changed at a time from the default).

Per row: the replicate-mean ``R1/R2`` (ratio of the replicate means, the paper's CFD-DEM
statistic) at t* 200, 300 and 500 and the time it first reaches 1; the replicate-mean ``t*_vv``
(mean of the replicates' own onsets) with its standard error; the number of replicates whose own
``R1/R2`` reaches 1 by t* 200 ("single crossings", the paper's "at least one replicate"); and
the fraction clustered by t* 200, 300 and 500 (Kaplan-Meier of the replicates' onsets, the
fraction rule of :mod:`hcsflow.criteria.survival`) with its 90% percentile bootstrap interval
over replicates (seeded). Two more rows re-judge the default's runs: with the floor shell
edges, and with the mean of the replicates' ratios instead of the ratio of their means. The
paper's MFiX-DEM crosses at t* 255 (L* 36); 28/493, 32/323, 40/443 at the other sizes. A
second table compares, replicate by replicate, the studies that differ only in one kernel's
grid, and the default against the Gaussian of FWHM 1 d (``PAIRS``, where both have run): the
change of the replicate-mean R1/R2 with a paired bootstrap interval.

With ``--pair-sizes A_DIR A_STUDY B_DIR B_STUDY`` it prints instead one table for two studies of
several sizes from the same initial states (for example a setting at phi 0.3 against the same
condition's Fig. 1 runs): per L*, each study's replicate-mean R1/R2 at t* 200 with its
bootstrap interval, the paired change, and the replicates of each whose own R1/R2 reaches 1 by
then.

Usage: ``python scripts/study_cfd_dem_settings.py RESULTS_DIR [--out FILE.md]`` after
``snakemake --cores 2 --configfile config/study_cfd_dem_settings.yaml`` (the workflow resumes
after an interruption; each study is about 18 core-minutes by ``hcsflow estimate``).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from hcsflow.criteria import CriteriaOptions, assess
from hcsflow.criteria.series import (
    first_crossing,
    mass_modes_at,
    mean_series,
    replicate_series,
    runs_by_size,
)
from hcsflow.criteria.survival import Onsets, fraction_at
from hcsflow.output import open_runs, run_paths

#: Study name -> what differs from the default.
SETTINGS: dict[str, str] = {
    "s26_default": "default then (cells of 2 d, trilinear kernel, coll_fraction 10, 20 substeps, "
                   "pressure force)",
    "s26_cell3": "gas cells of 3 d",
    "s26_cell4": "gas cells of 4 d",
    "s26_no_pressure_force": "no pressure-gradient force",
    "s26_gauss3_cell2": "Gaussian kernel of FWHM 3 d, cells of 2 d",
    "s26_cell15": "gas cells of 1.5 d",
    "s26_gauss1_cell1": "Gaussian kernel of FWHM 1 d, cells of 1 d",
    "s26_gauss1_cell075": "Gaussian kernel of FWHM 1 d, cells of 0.75 d (its second grid)",
    "s26_coll20": "stiffer contacts: coll_fraction 20",
    "s26_substeps40": "40 DEM substeps per coupling step",
    "s26_own_cell": "nearest-cell kernel (a particle sees its own cell's gas only)",
    "s26_own_cell3": "nearest-cell kernel, cells of 3 d (its second grid)",
    "s26_default_L32": "default, L* 32 (the runs of Fig. 1's phi 0.1, e 0.9 study)",
    "s26_own_cell3_L32": "nearest-cell kernel, cells of 3 d, L* 32",
    "s26_viscous_full": "the full volume-averaged viscous stress, div(eps tau)",
}
TIMES = (200.0, 300.0, 500.0)
#: Pairs of studies compared replicate by replicate (the same initial states): those that
#: differ only in the grid of one kernel (the default rule's "stops moving when the grid
#: changes"), and the default against the kernel closest to the DNS modes.
PAIRS: tuple[tuple[str, str], ...] = (
    ("s26_default", "s26_cell15"),
    ("s26_default", "s26_cell3"),
    ("s26_gauss1_cell1", "s26_gauss1_cell075"),
    ("s26_own_cell", "s26_own_cell3"),
    ("s26_default", "s26_gauss1_cell1"),
)
PAPER_CROSSING_L36 = 255.0


def _fraction_interval(onsets: Onsets, t: float, samples: int = 2000, seed: int = 0
                       ) -> tuple[float, float, float]:
    """F(t) and its 90% percentile bootstrap interval over replicates."""
    f = float(fraction_at(onsets, [t])[0])
    rng = np.random.default_rng(seed)
    n = onsets.time.size
    picks = rng.integers(0, n, size=(samples, n))
    boot = [float(fraction_at(Onsets(onsets.time[p], onsets.end[p]), [t])[0]) for p in picks]
    lo, hi = np.quantile(boot, [0.05, 0.95], method="inverted_cdf")
    return f, float(lo), float(hi)


def _ratio_interval(series: list, t: float, mean_of_ratios: bool, samples: int = 2000,
                    seed: int = 0) -> str:
    """90% percentile bootstrap interval over replicates of the replicate-mean R1/R2 at ``t``
    (the ratio of the means, or the mean of the ratios)."""
    r1, r2 = mass_modes_at(series, t)
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, r1.size, size=(samples, r1.size))
    boot = ((r1 / r2)[picks].mean(axis=1) if mean_of_ratios
            else r1[picks].mean(axis=1) / r2[picks].mean(axis=1))
    lo, hi = np.quantile(boot, [0.05, 0.95], method="inverted_cdf")
    return f"[{lo:.2f}, {hi:.2f}]"


def paired_row(runs_a: list, runs_b: list, label: str, samples: int = 2000, seed: int = 0,
               times: tuple[float, ...] = TIMES) -> str:
    """The change of the replicate-mean R1/R2 (ratio of the means) from setting a to b at
    ``times`` (t* 200, 300 and 500), with its 90% percentile bootstrap interval over the
    replicates both have, resampled together (each replicate starts from the same state in
    both): an interval that excludes 0 is a move beyond the replicate scatter."""
    by_a = {int(r.attrs["replicate"]): r for r in runs_a}
    by_b = {int(r.attrs["replicate"]): r for r in runs_b}
    common = sorted(set(by_a) & set(by_b))
    t_end = min(float(r["t_star"].values[-1]) for r in [*by_a.values(), *by_b.values()])
    crit = CriteriaOptions(t_end=t_end)
    sa = [replicate_series(by_a[k], crit) for k in common]
    sb = [replicate_series(by_b[k], crit) for k in common]
    picks = np.random.default_rng(seed).integers(0, len(common), size=(samples, len(common)))
    cells = []
    for t in times:
        if t > t_end:
            continue
        (a1, a2), (b1, b2) = mass_modes_at(sa, t), mass_modes_at(sb, t)
        diff = b1.mean() / b2.mean() - a1.mean() / a2.mean()
        boot = b1[picks].mean(1) / b2[picks].mean(1) - a1[picks].mean(1) / a2[picks].mean(1)
        lo, hi = np.quantile(boot, [0.05, 0.95], method="inverted_cdf")
        cells.append(f"{diff:+.2f} [{lo:+.2f}, {hi:+.2f}]")
    return f"| {label} | {len(common)} | " + " / ".join(cells) + " |"


def _crossings(runs: list, t: float) -> int:
    """Replicates whose own R1/R2 reaches 1 at or before ``t`` (as the criterion reads it:
    never at the first output)."""
    crit = CriteriaOptions(t_end=t)
    count = 0
    for r in runs:
        series = replicate_series(r, crit)
        count += bool(first_crossing(series.t, series.ratios()["c"]) <= t)
    return count


def paired_sizes(runs_a: list, runs_b: list, labels: tuple[str, str], t: float = 200.0) -> str:
    """Two multi-size studies from the same initial states, size by size at ``t`` (module doc):
    Markdown rows ``| L* | a [interval] | b [interval] | change [paired interval] | crossings a
    | crossings b |``."""
    sa, sb = runs_by_size(runs_a), runs_by_size(runs_b)
    lines = [f"| L* | {labels[0]}: mean R1/R2 at t* {t:g} [90% bootstrap] | {labels[1]} | change "
             f"[90% paired bootstrap] | replicates crossing by t* {t:g}: {labels[0]} | "
             f"{labels[1]} |", "|---|---|---|---|---|---|"]
    crit = CriteriaOptions(t_end=t)
    for size in sorted(set(sa) & set(sb)):
        cells = []
        for runs in (sa[size], sb[size]):
            series = [replicate_series(r, crit) for r in runs]
            r1, r2 = mass_modes_at(series, t)
            cells.append(f"{r1.mean() / r2.mean():.2f} {_ratio_interval(series, t, False)}")
        change = paired_row(sa[size], sb[size], "", times=(t,)).split("|")[3].strip()
        lines.append(f"| {size:g} | {cells[0]} | {cells[1]} | {change} | "
                     f"{_crossings(sa[size], t)} of {len(sa[size])} | "
                     f"{_crossings(sb[size], t)} of {len(sb[size])} |")
    return "\n".join(lines)


def row(runs: list, label: str, spectrum: str = "sum", mean_of_ratios: bool = False) -> str:
    """One row of the table (module doc) for the runs of one setting."""
    t_end = min(float(r["t_star"].values[-1]) for r in runs)
    result = assess(runs, t_end=t_end, spectrum=spectrum, replicate_rule="mean")
    crit = CriteriaOptions(t_end=t_end, spectrum=spectrum)
    series = [replicate_series(r, crit) for r in runs]
    if mean_of_ratios:
        t = series[0].t
        ratio = np.mean([s.ratios()["c"] for s in series], axis=0)
    else:
        ms = mean_series(runs, crit)
        t, ratio = ms.t, ms.ratios()["c"]
    at = [f"{float(np.interp(x, t, ratio)):.2f} {_ratio_interval(series, x, mean_of_ratios)}"
          for x in TIMES if x <= t_end]
    cross = first_crossing(t, ratio)
    reps = result.replicates
    tvv = reps["t_vv"].to_numpy(dtype=float)
    tvv = tvv[np.isfinite(tvv)]
    tvv_text = (f"{tvv.mean():.0f} +- {tvv.std(ddof=1) / math.sqrt(tvv.size):.0f}"
                if tvv.size > 1 else "-")
    single = int(((reps["t_c"] <= 200.0) & np.isfinite(reps["t_c"])).sum())
    onsets = Onsets(reps["t_c"].to_numpy(dtype=float), reps["t_last"].to_numpy(dtype=float))
    fractions = []
    for x in TIMES:
        if x <= t_end:
            f, lo, hi = _fraction_interval(onsets, x)
            fractions.append(f"{f:.1f} [{lo:.1f}, {hi:.1f}]")
    cross_text = f"{cross:.0f}" if np.isfinite(cross) else f"> {t_end:.0f}"
    return (f"| {label} | {len(runs)} | " + " / ".join(at) + f" | "
            f"{cross_text} | {tvv_text} | {single} | " + " / ".join(fractions) + " |")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path, nargs="?",
                        help="the study's results/ directory (not with --pair-sizes)")
    parser.add_argument("--out", type=Path, help="write the Markdown table here too")
    parser.add_argument("--pair-sizes", nargs=4, metavar=("A_DIR", "A_STUDY", "B_DIR", "B_STUDY"),
                        help="compare two multi-size studies size by size (module doc)")
    args = parser.parse_args(argv)
    if args.pair_sizes:
        a_dir, a_study, b_dir, b_study = args.pair_sizes
        runs = [open_runs(run_paths([Path(d) / "runs" / "cfd_dem" / st])[0])
                for d, st in ((a_dir, a_study), (b_dir, b_study))]
        print(paired_sizes(runs[0], runs[1], (a_study, b_study)))
        return 0
    if args.results is None:
        parser.error("RESULTS_DIR is required (or --pair-sizes)")
    lines = [
        "| setting | replicates | mean R1/R2 at t* 200 / 300 / 500 [90% bootstrap] | "
        "mean crosses 1 at t* | mean t*_vv | replicates crossing by t* 200 | "
        "fraction clustered by t* 200 / 300 / 500 [90% bootstrap] |",
        "|---|---|---|---|---|---|---|",
    ]
    found: dict[str, list] = {}
    for study, label in SETTINGS.items():
        directory = args.results / "runs" / "cfd_dem" / study
        try:
            runs = open_runs(run_paths([directory])[0]) if directory.is_dir() else []
        except FileNotFoundError:  # started, no run finished yet
            runs = []
        found[study] = runs
        if not runs:
            lines.append(f"| {label} | not run | | | | | |")
            continue
        lines.append(row(runs, label))
        if study == "s26_default":
            lines.append(row(runs, "default, floor shell edges", spectrum="floor"))
            lines.append(row(runs, "default, mean of the replicates' ratios",
                             mean_of_ratios=True))
    lines.append(f"\nThe paper's MFiX-DEM: the replicate mean crosses 1 at t* "
                 f"{PAPER_CROSSING_L36:g} at L* 36.")
    pairs = [(a, b) for a, b in PAIRS if found.get(a) and found.get(b)]
    if pairs:
        lines += ["", "| change | replicates | change of the mean R1/R2 at t* 200 / 300 / "
                  "500 [90% paired bootstrap] |", "|---|---|---|"]
        lines += [paired_row(found[a], found[b], f"{SETTINGS[a]} -> {SETTINGS[b]}")
                  for a, b in pairs]
    text = "\n".join(lines)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
