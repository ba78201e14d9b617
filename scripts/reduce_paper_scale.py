"""Reduce a paper-scale study (config/paper_cfd_dem.yaml, config/paper_tfm.yaml) to small files.

The study itself is a workflow run (`snakemake --cores 2 --configfile config/paper_cfd_dem.yaml`,
about 1.8 core-hours); its run files are far too large to commit. This script writes, from its
``results/`` directory, what ``docs/paper-scale/`` holds (the figure is named after the method,
``fig1_<method>``; only the replicates the config asks for are read):

- ``tables/<study>_critical_size.csv`` and ``<study>_stability.csv``: the workflow's own tables
  (paper rule: replicate mean of R1/R2 reaching 1 by t* 200, shell-sum spectra);
- ``tables/<study>_critical_size_time.csv`` (``L*_c(t*)`` under the study's rule and the
  fraction rule), ``<study>_onsets.csv`` (every replicate's onset times, censored where there is
  none) and ``<study>_fraction_clustered.csv`` (Kaplan-Meier per size), computed here from the
  run files with the study's criteria (:mod:`hcsflow.criteria.time_dependence`), and the figure
  ``critical_size_time_<method>.png`` of every study;
- ``fig1_cfd_dem.{png,svg,csv}``: the CFD-DEM rows of the paper's Fig. 1 (L*_c against phi at
  Re_T0 5, e 0.9 and 0.8);
- ``phi01_e09_crossings.csv``: phi 0.1, e 0.9 per size: the replicate-mean crossing time of R1/R2
  within t* 500 and the number of replicates with R1/R2 >= 1 by t* 200, beside the paper's
  numbers (its text: crossing times (28, 493), (32, 323), (36, 255), (40, 443); sizes 32, 36 and
  40 each with at least one such replicate);
- ``phi01_e09_rules.csv``: phi 0.1, e 0.9 judged by other rules (mean rule by t* 200, 300, 500;
  any replicate by t* 200), the paper's "slightly different criteria";
- ``phi01_e09_diagnostics.png``: T/T0, R1/R2, P1/P2 against t* for those sizes;
- ``config_<method>.yaml``, ``provenance_<method>.json``: the config, the commit that ran it
  and the software versions.

Usage: ``python scripts/reduce_paper_scale.py RESULTS_DIR --config config/paper_cfd_dem.yaml
--commit HASH [--out docs/paper-scale] [--only STUDY ...]``.

With ``--only`` only the named studies are read from ``RESULTS_DIR``; the config's other studies
must already be reduced in ``--out`` (their three tables there), and the figures are drawn from
all of them. ``provenance_<method>.json`` then keeps each study's own commit (``commits``), so a
folder can gather studies run at different commits, as when a study is added after the run
files of the others are gone.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
from pathlib import Path

import pandas as pd

from hcsflow.config import prepare_config
from hcsflow.criteria import assess_tables, write_tables
from hcsflow.criteria.tables import STUDY_TABLES, study_table
from hcsflow.figures.critical_size import fig1_critical_size_phi
from hcsflow.figures.critical_size_time import critical_size_time_figure
from hcsflow.figures.diagnostics import diagnostics
from hcsflow.output import open_runs
from hcsflow.provenance import software_versions

#: The paper's text on phi 0.1, e 0.9, Re_T0 5 (CFD-DEM): replicate-mean crossing time of
#: R1/R2 = 1 per size, and whether at least one replicate had R1/R2 > 1 at t* 200.
PAPER_PHI01_E09 = {28.0: (493.0, None), 32.0: (323.0, True), 36.0: (255.0, True),
                   40.0: (443.0, True)}
PAPER_LC_PHI01_E09 = (36.0, 4.0)  # L*_c = 36 +- 4, chosen by hand in the paper
STUDY_PHI01_E09 = "fig1_cfd_dem_phi01_e09"


def run_files(results: Path, study: str, method: str = "cfd_dem",
              replicates: int | None = None) -> list[Path]:
    """The run files of a study (not the final-state files beside them), replicates
    ``0 .. replicates - 1`` only when ``replicates`` is given."""
    files = sorted(p for p in (results / "runs" / method / study).rglob("rep*.nc")
                   if not p.name.endswith(".final.nc")
                   and (replicates is None or int(p.stem[3:]) < replicates))
    if not files:
        raise SystemExit(f"no run files of study {study!r} under {results / 'runs'}")
    return files


def copy_tables(results: Path, studies: list[str], out: Path) -> list[Path]:
    tables = out / "tables"
    tables.mkdir(parents=True, exist_ok=True)
    copied = []
    for study in studies:
        for role in ("summary", "sizes"):
            src = results / "tables" / study_table(study, role)
            if not src.exists():
                raise SystemExit(f"missing {src}: has the study finished?")
            copied.append(Path(shutil.copy2(src, tables / src.name)))
    return copied


def time_tables(results: Path, config: dict, method: str, out: Path) -> list[Path]:
    """L*_c(t*), the onsets and the fractions clustered of every study of the (prepared)
    config, from its run files, with the study's own criteria; returns the L*_c(t*) tables."""
    written = []
    for study in config["studies"]:
        criteria = dict(study["criteria"])
        t_end = criteria.pop("t_end")
        runs = open_runs(run_files(results, study["name"], method, int(study["replicates"])))
        name = out / "tables" / study["name"]
        time_csv = out / "tables" / study_table(study["name"], "time")
        write_tables(runs, None, None, time_csv=time_csv,
                     onsets_csv=f"{name}_onsets.csv",
                     fractions_csv=f"{name}_fraction_clustered.csv", with_fraction=True,
                     t_end=t_end, **{k: v for k, v in criteria.items() if v is not None})
        written.append(time_csv)
    return written


def phi01_tables(runs: list, out: Path) -> None:
    """Crossing times and replicate counts of phi 0.1, e 0.9 beside the paper's, and verdicts
    under other rules."""
    t_last = min(float(r["t_star"].values[-1]) for r in runs)
    sizes_late, _, _ = assess_tables(runs, t_end=t_last, replicate_rule="mean")
    _, reps_200, _ = assess_tables(runs, t_end=200.0, replicate_rule="mean")
    rows = []
    for _, s in sizes_late.iterrows():
        size = float(s["box_length"])
        reps = reps_200[reps_200["box_length"] == size]
        # the replicate table's t_c is the first crossing over the whole run (to t* 500)
        n_any = int(((reps["t_c_flag"] == "crossed") & (reps["t_c"] <= 200.0)).sum())
        paper_t, paper_any = PAPER_PHI01_E09.get(size, (math.nan, None))
        rows.append({
            "box_length": size,
            "n_replicates": int(s["n_replicates"]),
            "t_c_mean": s["t_c"],
            "t_c_mean_flag": s["t_c_flag"],
            "paper_t_c_mean": paper_t,
            "mean_unstable_by_200": bool(s["t_c"] <= 200.0) if s["t_c"] == s["t_c"] else False,
            "paper_mean_unstable_by_200": False if size in PAPER_PHI01_E09 else None,
            "n_replicates_R1R2_ge_1_by_200": n_any,
            "paper_some_replicate_by_200": paper_any,
            "R1R2_mean_max_until_t_end": s["ratio_c_max"],
            "t_end": t_last,
        })
    pd.DataFrame(rows).to_csv(out / "phi01_e09_crossings.csv", index=False)

    verdicts = []
    for label, t_end, rule in (("paper rule: mean by t* 200", 200.0, "mean"),
                               ("mean by t* 300", 300.0, "mean"),
                               ("mean by t* 500", min(500.0, t_last), "mean"),
                               ("any replicate by t* 200", 200.0, "any")):
        _, _, summary = assess_tables(runs, t_end=t_end, replicate_rule=rule)
        s = summary.iloc[0]
        verdicts.append({"rule": label, "t_end": t_end, "replicate_rule": rule,
                         "stable_sizes": s["stable_sizes"], "unstable_sizes": s["unstable_sizes"],
                         "L_c": s["L_c"], "L_c_lower": s.get("L_c_lower"),
                         "L_c_upper": s.get("L_c_upper"), "status": s["status"]})
    pd.DataFrame(verdicts).to_csv(out / "phi01_e09_rules.csv", index=False)
    # the svg and the numbers would be MBs: the png only
    diagnostics(runs, [out / "phi01_e09_diagnostics.png"])
    (out / "phi01_e09_diagnostics.nc").unlink(missing_ok=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("results", type=Path, help="the study's results/ directory")
    parser.add_argument("--config", type=Path, required=True, help="the config that ran it")
    parser.add_argument("--commit", required=True, help="the commit that ran it")
    parser.add_argument("--out", type=Path, default=Path("docs/paper-scale"))
    parser.add_argument("--only", nargs="+", metavar="STUDY",
                        help="reduce only these studies of the config; the others' tables must "
                             "be in --out already")
    args = parser.parse_args(argv)

    import yaml

    config = prepare_config(yaml.safe_load(args.config.read_text()))
    by_name = {s["name"]: s for s in config["studies"]}
    studies = list(by_name)
    methods = sorted({s["method"] for s in config["studies"]})
    if len(methods) != 1:
        raise SystemExit(f"one method per paper-scale config, got {methods}")
    method = methods[0]
    reduced = studies if args.only is None else list(dict.fromkeys(args.only))
    unknown = [s for s in reduced if s not in by_name]
    if unknown:
        raise SystemExit(f"--only: {unknown} not studies of {args.config} (it has {studies})")
    kept = [s for s in studies if s not in reduced]
    missing = [s for s in kept for role in STUDY_TABLES
               if not (args.out / "tables" / study_table(s, role)).exists()]
    if missing:
        raise SystemExit(f"--only: the tables of {sorted(set(missing))} are not in "
                         f"{args.out / 'tables'}; reduce them from their run files first")
    args.out.mkdir(parents=True, exist_ok=True)
    copy_tables(args.results, reduced, args.out)
    summaries = [args.out / "tables" / study_table(s, "summary") for s in studies]
    fig = f"fig1_{method}"
    fig1_critical_size_phi(summaries, [args.out / f"{fig}.png", args.out / f"{fig}.svg"],
                           re_t0=5.0, restitutions=(0.9, 0.8), data=args.out / f"{fig}.csv")
    time_tables(args.results, {**config, "studies": [by_name[s] for s in reduced]}, method,
                args.out)
    timed = [args.out / "tables" / study_table(s, "time") for s in studies]
    critical_size_time_figure(timed, [args.out / f"critical_size_time_{method}.png"],
                              data=args.out / f"critical_size_time_{method}.csv")
    if STUDY_PHI01_E09 in reduced:
        phi01_tables(open_runs(run_files(args.results, STUDY_PHI01_E09, method,
                                         int(by_name[STUDY_PHI01_E09]["replicates"]))),
                     args.out)
    config_copy = args.out / f"config_{method}.yaml"
    if not (config_copy.exists() and config_copy.samefile(args.config)):
        shutil.copy2(args.config, config_copy)
    provenance = args.out / f"provenance_{method}.json"
    before = json.loads(provenance.read_text()) if provenance.exists() else {}
    commits = {s: before.get("commits", {}).get(s, before.get("commit")) for s in kept}
    commits.update({s: args.commit for s in reduced})
    provenance.write_text(json.dumps(
        {"commit": args.commit, "config": f"config_{method}.yaml", "studies": studies,
         "reduced": reduced, "commits": {s: commits[s] for s in studies},
         "software": software_versions()}, indent=2, default=str) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
