"""How much does each open choice of the paper's KT-TFM move its ``L*_c``? One table: a row per
Fig. 1 condition (phi 0.1, 0.2, 0.3; e 0.9, 0.8; Re_T0 5), a column per reading of
``config/study_tfm_open_choices.yaml`` (one setting changed at a time from the default), each
cell ``L*_c`` by the paper's TFM criterion at t* 200 with its bracketing sizes, and beside it
the largest ``dphi_max`` at t* 200 of the sizes (how far each verdict is from the 1% threshold).

Usage: ``python scripts/study_tfm_open_choices.py RESULTS_DIR [--out-csv FILE] [--out FILE.md]``
after ``snakemake --cores 2 --configfile config/study_tfm_open_choices.yaml``.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

#: Study prefix -> what differs from the default.
READINGS: dict[str, str] = {
    "default": "default: volume-averaged gas stress, full R_diss (mfix_exa), filter 4 d = FWHM",
    "gas_mfix": "gas_stress mfix (no eps_g; the default before issue 27)",
    "k2113": "k_form mfix_21_3 (MFiX 21.3: K = 0, dilute R0 at phi <= 0.1)",
    "sigma": "filter_width_meaning sigma (4 d = sigma)",
}
ROWS = ("phi01", "phi02", "phi03")


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def _cell(row: dict[str, str]) -> str:
    status = row["status"]
    if status == "bracketed":
        return f"{float(row['L_c']):g} [{float(row['L_c_lower']):g}, {float(row['L_c_upper']):g}]"
    if status == "all_unstable":
        return f"<= {float(row['L_c_upper']):g}"
    if status == "all_stable":
        return f"> {float(row['L_c_lower']):g}"
    return status


def collect(results: Path) -> list[dict[str, object]]:
    """One record per (reading, phi, e) with ``L*_c``, its status and sizes, from
    ``<results>/tables/s27_<reading>_<row>_critical_size.csv`` and ``..._stability.csv``."""
    out: list[dict[str, object]] = []
    for reading in READINGS:
        for row in ROWS:
            crit = results / "tables" / f"s27_{reading}_{row}_critical_size.csv"
            stab = results / "tables" / f"s27_{reading}_{row}_stability.csv"
            if not crit.exists():
                continue
            sizes = _rows(stab)
            for r in _rows(crit):
                mine = [s for s in sizes if s["restitution"] == r["restitution"]]
                out.append({
                    "reading": reading, "phi": float(r["phi"]),
                    "restitution": float(r["restitution"]), "re_t0": float(r["re_t0"]),
                    "status": r["status"], "L_c": r["L_c"], "L_c_lower": r["L_c_lower"],
                    "L_c_upper": r["L_c_upper"], "cell": _cell(r),
                    "stable_sizes": r["stable_sizes"], "unstable_sizes": r["unstable_sizes"],
                    "dphi_max_at_t_end": " ".join(
                        f"{float(s['box_length']):g}:{float(s['dphi_max_at_t_end']):.3g}"
                        for s in mine),
                })
    return out


def markdown(records: list[dict[str, object]]) -> str:
    readings = [k for k in READINGS if any(r["reading"] == k for r in records)]
    lines = ["| phi | e | " + " | ".join(readings) + " |",
             "|---|---|" + "---|" * len(readings)]
    keys = sorted({(r["phi"], r["restitution"]) for r in records},
                  key=lambda k: (k[0], -k[1]))
    for phi, e in keys:
        cells = []
        for k in readings:
            hit = [r for r in records if r["reading"] == k and (r["phi"], r["restitution"])
                   == (phi, e)]
            cells.append(str(hit[0]["cell"]) if hit else "not run")
        lines.append(f"| {phi:g} | {e:g} | " + " | ".join(cells) + " |")
    lines.append("")
    lines += [f"- `{k}`: {READINGS[k]}" for k in readings]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path, help="the workflow's results/ directory")
    ap.add_argument("--out-csv", type=Path, help="write the records as CSV here")
    ap.add_argument("--out", type=Path, help="write the markdown table here")
    args = ap.parse_args(argv)
    records = collect(args.results)
    if not records:
        print(f"no s27_* critical-size tables under {args.results / 'tables'}; run "
              "config/study_tfm_open_choices.yaml first", file=sys.stderr)
        return 1
    if args.out_csv:
        with args.out_csv.open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(records[0]))
            w.writeheader()
            w.writerows(records)
    text = markdown(records)
    if args.out:
        args.out.write_text(text)
    print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
