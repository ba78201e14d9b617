"""How much do the verdicts depend on the spectrum definition and the rules? Re-judge run files.

Every run file holds the spectra in four variants (shell sums over round(|n|) = m, the default;
shell averages; sums over floor(|n|) = m; the six axis vectors), so the paper's criteria can be
applied to the same runs with each definition and rule without rerunning. This prints, per
study and condition, the stable and unstable sizes and L*_c under each combination, as a
Markdown table (see docs/criteria.md).

Usage: ``python scripts/criteria_variants.py results/runs [--t-end T] [--out FILE.md]``; the
runs are grouped by ``<method>/<study>`` below the directory, and ``t_end`` defaults to each
run's own ``t_end``. ``python scripts/criteria_variants.py --null`` prints instead how each
variant reads the null case: 150 random initial states (phi 0.1-0.3, L* 6-40), the same ones
the tests use, which must all read stable.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from hcsflow.criteria import assess_tables
from hcsflow.initial import initial_state_dataset
from hcsflow.output import open_runs
from hcsflow.spectra import VARIANTS, mode_ratios, particle_spectra_dataset

#: The null states of the tests (tests/conftest.py): 5 solids fractions x 30 box sizes.
NULL_PHIS = (0.1, 0.15, 0.2, 0.25, 0.3)
NULL_SIZES = tuple(round(6.0 + 34.0 * j / 29, 2) for j in range(30))

#: (label, options): the default, each other spectrum variant, the other rules, the old rule.
COMBINATIONS: tuple[tuple[str, dict], ...] = (
    ("paper rule, shell sums (default)", {}),
    ("shell sums, floor binning", {"spectrum": "floor"}),
    ("axis vectors only", {"spectrum": "axis"}),
    ("shell averages", {"spectrum": "average"}),
    ("shell averages, initial state counted (before Dec 2026)",
     {"spectrum": "average", "count_initial": True}),
    ("ratio at t_end instead of by t_end", {"time_rule": "at_t_end"}),
    ("any replicate", {"replicate_rule": "any"}),
    ("replicate mean", {"replicate_rule": "mean"}),
    ("fraction rule (F >= 0.5, 90% bootstrap interval)", {"replicate_rule": "fraction"}),
)


def study_rows(runs: list, t_end: float, method: str) -> list[str]:
    rows = []
    for label, options in COMBINATIONS:
        if method == "tfm" and "time_rule" in options:
            continue  # the TFM's dphi_max criterion is judged at t_end only
        _, _, summary = assess_tables(runs, t_end=t_end, **options)
        for _, s in summary.iterrows():
            where = f" (Re_T0 {s['re_t0']:g}, phi {s['phi']:g}, e {s['restitution']:g})" if (
                len(summary) > 1) else ""
            lc = "" if s["L_c"] != s["L_c"] else f"{s['L_c']:.3g}"
            if options.get("replicate_rule") == "fraction" and lc:
                bounds = [("open" if b != b else f"{b:.3g}") for b in (s["L_c_lower"],
                                                                       s["L_c_upper"])]
                lc += f" [{bounds[0]}, {bounds[1]}]"
            rows.append(f"| {label}{where} | {s['stable_sizes'] or '-'} | "
                        f"{s['unstable_sizes'] or '-'} "
                        f"| {lc} | {s['status']} |")
    return rows


def null_table() -> list[str]:
    """Largest and median ratios of each variant over the null states, and how many fire."""
    ratios: dict[str, list[tuple[float, float]]] = {v: [] for v in VARIANTS}
    for i, phi in enumerate(NULL_PHIS):
        for j, box_length in enumerate(NULL_SIZES):
            ds = initial_state_dataset(phi, box_length, seed=5000 + i, replicate=j)
            spectra = particle_spectra_dataset(ds["position"].values, ds["velocity"].values,
                                               box_length)
            for variant in VARIANTS:
                r = mode_ratios(spectra, variant)
                ratios[variant].append((float(r["R1/R2"]), float(r["P1/P2"])))
    lines = [
        "| variant | largest R1/R2 | largest P1/P2 | median P1/P2 | states with a ratio >= 1 |",
        "|---|---|---|---|---|",
    ]
    for variant, values in ratios.items():
        r, p = np.array(values).T
        fired = int(np.sum((r >= 1.0) | (p >= 1.0)))
        lines.append(f"| `{variant}` | {r.max():.2f} | {p.max():.2f} | {np.median(p):.2f} | "
                     f"{fired} of {r.size} |")
    return lines


def judged_tables(runs_dir: Path, t_end: float | None) -> list[str]:
    """One Markdown table per ``<method>/<study>`` below ``runs_dir``."""
    lines = []
    for study_dir in sorted(p for p in runs_dir.glob("*/*") if p.is_dir()):
        runs = open_runs(sorted(p for p in study_dir.glob("*/rep*.nc")
                                if not p.name.endswith(".final.nc")))
        if not runs:
            continue
        method = str(runs[0].attrs["method"])
        end = t_end or min(float(r.attrs["t_end"]) for r in runs)
        values = {k: ", ".join(f"{v:g}" for v in sorted({float(r.attrs[k]) for r in runs}))
                  for k in ("phi", "restitution", "re_t0")}
        lines += [
            f"### {study_dir.name} ({method}, phi {values['phi']}, e {values['restitution']}, "
            f"Re_T0 {values['re_t0']}, t_end {end:g}, {len(runs)} runs)",
            "",
            "| criterion | stable sizes | unstable sizes | L*_c | status |",
            "|---|---|---|---|---|",
            *study_rows(runs, end, method),
            "",
        ]
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs_dir", type=Path, nargs="?",
                        help="directory holding <method>/<study>/")
    parser.add_argument("--null", action="store_true", help="the null-state table instead")
    parser.add_argument("--t-end", type=float, help="t* of the criteria (default: the runs')")
    parser.add_argument("--out", type=Path, help="write the Markdown here too")
    args = parser.parse_args(argv)
    if args.null == (args.runs_dir is not None):
        parser.error("give a runs directory or --null")
    lines = null_table() if args.null else judged_tables(args.runs_dir, args.t_end)
    text = "\n".join(lines)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
