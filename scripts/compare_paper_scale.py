"""Two reductions of the same paper-scale studies side by side (for example two CFD-DEM kernels).

Reads the ``tables/`` of two folders that ``scripts/reduce_paper_scale.py`` wrote from runs of
the same studies (same names, sizes, seed and criterion) and prints Markdown: per study, the
``L*_c`` of the paper's rule (the study's replicate rule by its ``t_end``) and of the fraction
rule (half the replicates clustered, with its bootstrap interval) at the criterion's ``t_end``;
per size, the largest replicate-mean R1/R2 by then, the verdict and the replicates clustered.
The replicate sets differ in their realisations (round-off alone makes another one), so the
comparison is unpaired: a size whose largest mean changes by less than the replicate scatter
(``docs/cfd_dem.md``: 0.1-0.2 at 10 replicates) has not moved.

With ``--runs-b RESULTS_DIR`` (the ``results/`` of B's workflow run) each change gets a 90%
half-width from B's replicates: the bootstrap standard error ``se`` of B's largest mean (over
B's replicates, seeded), times ``1.645 sqrt(2)``, i.e. assuming A's replicates scatter as B's
(a reduction keeps no replicate's own series, so A's scatter cannot be resampled); a change
larger than that is beyond the scatter. (Not a percentile interval: the maximum over time of
a resampled mean is biased upwards, most where the series is flat and noisy.)

Usage: ``python scripts/compare_paper_scale.py A_DIR B_DIR [--labels A B] [--studies S ...]
[--runs-b RESULTS_DIR]``.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from hcsflow.criteria import CriteriaOptions
from hcsflow.criteria.series import mass_modes_at, replicate_series, runs_by_size
from hcsflow.criteria.tables import study_table
from hcsflow.output import open_runs, run_paths


def _lc(summary: pd.DataFrame) -> str:
    """``L*_c`` of the paper's rule as the workflow's summary table states it."""
    row = summary.iloc[0]
    lo, hi, lc = row["L_c_lower"], row["L_c_upper"], row["L_c"]
    if row["status"] == "all_stable":
        return f"> {lo:g}"
    if row["status"] == "all_unstable":
        return f"< {hi:g}"
    text = f"{lc:g} in [{lo:g}, {hi:g}]"
    return text + (" (non-monotone)" if row["status"] == "non_monotone" else "")


def _fraction_lc(time_table: pd.DataFrame) -> str:
    """The fraction rule's ``L*_c`` at the last time of the table, with its interval."""
    rows = time_table[time_table["replicate_rule"] == "fraction"]
    if rows.empty:
        return "-"
    row = rows.iloc[-1]
    lc, lo, hi = row["critical_size"], row["lower"], row["upper"]
    if row["status"] == "all_stable":
        return f"> {lo:g}"
    if isinstance(lc, float) and math.isnan(lc):
        return row["status"]

    def edge(v: float) -> str:
        return "-" if isinstance(v, float) and math.isnan(v) else f"{v:.1f}"
    return f"{lc:.1f} [{edge(lo)}, {edge(hi)}]"


def largest_mean_error(runs: list, t_end: float, samples: int = 2000, seed: int = 0
                       ) -> tuple[float, float]:
    """The largest replicate-mean R1/R2 (ratio of the means, the paper's CFD-DEM statistic) over
    t* <= ``t_end`` and its bootstrap standard error over the replicates (seeded)."""
    crit = CriteriaOptions(t_end=t_end)
    series = [replicate_series(r, crit) for r in runs]
    t = series[0].t
    t = t[t <= t_end]
    r1, r2 = mass_modes_at(series, t)
    value = float((r1.mean(0) / r2.mean(0)).max())
    picks = np.random.default_rng(seed).integers(0, len(runs), size=(samples, len(runs)))
    boot = (r1[picks].mean(1) / r2[picks].mean(1)).max(axis=1)
    return value, float(boot.std(ddof=1))


def _runs_by_size(results: Path, study: str, method: str = "cfd_dem") -> dict[float, list]:
    return runs_by_size(open_runs(run_paths([results / "runs" / method / study])[0]))


def study_tables(folder: Path, study: str) -> dict[str, pd.DataFrame] | None:
    """The three tables of a study in a reduction folder, or None where it has none."""
    t = folder / "tables"
    paths = {"stability": t / study_table(study, "sizes"),
             "summary": t / study_table(study, "summary"),
             "time": t / study_table(study, "time")}
    if not all(p.exists() for p in paths.values()):
        return None
    return {k: pd.read_csv(p) for k, p in paths.items()}


def compare(a: Path, b: Path, labels: tuple[str, str], studies: list[str],
            runs_b: Path | None = None) -> str:
    """The Markdown comparison of the studies both folders hold (with ``runs_b``, B's
    bootstrap intervals, module doc)."""
    out = []
    for study in studies:
        ta, tb = study_tables(a, study), study_tables(b, study)
        if ta is None or tb is None:
            continue
        s = ta["stability"].iloc[0]
        t_end = float(s["t_end"])
        out.append(f"#### {study}: phi {s['phi']:g}, e {s['restitution']:g}, Re_T0 {s['re_t0']:g}"
                   f" (by t* {t_end:g})\n")
        out.append(f"`L*_c`, paper rule: {labels[0]} {_lc(ta['summary'])}, {labels[1]} "
                   f"{_lc(tb['summary'])}; fraction rule: {labels[0]} "
                   f"{_fraction_lc(ta['time'])}, {labels[1]} {_fraction_lc(tb['time'])}.\n")
        sized = _runs_by_size(runs_b, study) if runs_b is not None else {}
        extra = " 90% half-width | beyond the scatter |" if sized else ""
        out.append(f"| L* | largest mean R1/R2: {labels[0]} | {labels[1]} | change |{extra} "
                   f"verdict: {labels[0]} | {labels[1]} | replicates clustered: {labels[0]} | "
                   f"{labels[1]} |")
        out.append("|---" * (10 if sized else 8) + "|")
        sa = ta["stability"].set_index("box_length")
        sb = tb["stability"].set_index("box_length")
        for size in sorted(set(sa.index) | set(sb.index)):
            ra = sa.loc[size] if size in sa.index else None
            rb = sb.loc[size] if size in sb.index else None

            def cell(r, key, fmt="{:.2f}"):
                return "-" if r is None else fmt.format(r[key])
            change = ("-" if ra is None or rb is None
                      else f"{rb['ratio_c_max'] - ra['ratio_c_max']:+.2f}")
            boot = ""
            if sized:
                if size in sized and ra is not None and rb is not None:
                    _, se = largest_mean_error(sized[size], t_end)
                    half = 1.645 * math.sqrt(2.0) * se
                    beyond = abs(rb["ratio_c_max"] - ra["ratio_c_max"]) > half
                    boot = f" {half:.2f} | {'**yes**' if beyond else 'no'} |"
                else:
                    boot = " - | - |"
            out.append(
                f"| {size:g} | {cell(ra, 'ratio_c_max')} | {cell(rb, 'ratio_c_max')} | {change} |"
                f"{boot} "
                f"{cell(ra, 'state', '{}')} | {cell(rb, 'state', '{}')} | "
                f"{cell(ra, 'n_replicates_unstable', '{:d}')} of {cell(ra, 'n_replicates', '{:d}')}"
                f" | {cell(rb, 'n_replicates_unstable', '{:d}')} of "
                f"{cell(rb, 'n_replicates', '{:d}')} |")
        out.append("")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("a", type=Path)
    p.add_argument("b", type=Path)
    p.add_argument("--labels", nargs=2, default=("A", "B"))
    p.add_argument("--runs-b", type=Path, default=None,
                   help="B's results/ directory: bootstrap intervals of B's largest means")
    p.add_argument("--studies", nargs="+", default=None,
                   help="study names (default: every study with a stability table in B)")
    args = p.parse_args(argv)
    sizes_suffix = study_table("", "sizes")
    studies = args.studies or sorted(
        q.name.removesuffix(sizes_suffix) for q in (args.b / "tables").glob("*" + sizes_suffix))
    text = compare(args.a, args.b, tuple(args.labels), studies, args.runs_b)
    if not text:
        print(f"no study has tables in both {args.a} and {args.b}", file=sys.stderr)
        return 1
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
