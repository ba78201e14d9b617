"""The ``hcsflow`` command line; the workflow's rules call its subcommands.

Subcommands: ``config check``, ``theory``, ``table1``, ``methods-table``, ``figure hcst``,
``initial``, ``spectra``, ``criteria``, ``run <method>`` and ``run-case`` (:mod:`hcsflow.run`,
for every method of :data:`hcsflow.backends.BACKENDS`), and each backend's ``validate <check>``
and ``bench <kernel>``, which its ``register_cli(validate, bench)`` adds (a backend's imports
stay light: no kernel compilation at import).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hcsflow import __version__
from hcsflow.backends import BACKENDS
from hcsflow.config import (
    ConfigError,
    check_case_arguments,
    check_initial_state_arguments,
    check_value,
    load_config,
)
from hcsflow.kinetic.hcst import K_FORMS


def _finite_float(text: str) -> float:
    """argparse type of every float option: no option of hcsflow takes a NaN or an infinity."""
    value = float(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: it must be a finite number")
    return value


_finite_float.__name__ = "float"  # argparse's message for a non-number: "invalid float value"


def _finite_floats(parser: argparse.ArgumentParser) -> None:
    """Make every float option of ``parser`` and of its sub-parsers refuse NaN and infinities
    (the backends' commands too), so that they exit with code 2 naming the option."""
    for action in parser._actions:
        if action.type is float:
            action.type = _finite_float
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                _finite_floats(sub)


def _check_at_least(label: str, value: int, low: int) -> None:
    if value < low:
        raise ConfigError(f"{label} = {value} is not allowed: it must be an integer >= {low}")


def _add_theory_args(p: argparse.ArgumentParser, many: bool) -> None:
    nargs = "+" if many else None
    p.add_argument("--phi", type=float, nargs=nargs, required=not many,
                   default=[0.1, 0.2, 0.3] if many else None, help="solids fraction(s), (0, 0.5)")
    p.add_argument("--restitution", type=float, nargs=nargs, required=not many,
                   default=[0.9, 0.8] if many else None, help="restitution(s), (0, 1]")
    p.add_argument("--re-t0", type=float, nargs=nargs, required=not many,
                   default=[5.0, 10.0, 30.0] if many else None,
                   help="initial thermal Reynolds number(s), > 0")
    p.add_argument("--rho-star", type=float, default=1000.0, help="rho_s/rho_f (default 1000)")
    p.add_argument("--k-form", choices=list(K_FORMS), default="mfix_exa",
                   help="form of R_diss: K(phi), or mfix_21_3 (default mfix_exa)")
    p.add_argument("--eps-m", type=float, default=0.01, help="lubrication cut-off in R0")


def _check_theory_args(args: argparse.Namespace) -> None:
    check_case_arguments(args, ("phi", "restitution", "re_t0", "rho_star", "eps_m"))


def _cmd_config_check(args: argparse.Namespace) -> int:
    from hcsflow.config import iter_cases

    cfg = load_config(args.config)
    print(f"{args.config}: valid")
    for study in cfg["studies"]:
        cases = list(iter_cases(study))
        print(f"  study {study['name']!r}: method {study['method']}, {len(cases)} cases x "
              f"{study['replicates']} replicates, t_end = {study['t_end']:g}")
    if args.show:
        print(json.dumps(cfg, indent=2))
    return 0


def _cmd_estimate(args: argparse.Namespace) -> int:
    from hcsflow.estimate import estimate_config, format_estimate, measured_runs

    _check_at_least("--cores", args.cores, 1)
    cfg = load_config(args.config)
    est = estimate_config(cfg)
    if args.compare:
        est["measured"] = measured_runs(cfg, args.compare)
    if args.json:
        print(json.dumps(est, indent=2))
        return 0
    print(f"{args.config}: estimated cost, before anything runs")
    print(format_estimate(est, args.cores))
    if args.compare:
        m = est["measured"]

        def ratio(value: float | None) -> str:
            return "-" if value is None else f"{value:.2f}"

        print(f"measured in {args.compare}: {m['runs']} of {m['runs_configured']} runs, "
              f"{m['cpu_seconds'] / 3600:.3f} CPU hours, {m['wall_seconds'] / 3600:.3f} h of "
              "job wall time"
              + (f"; {m['resumed']} resumed runs left out (their files time the last attempt "
                 "only)" if m["resumed"] else ""))
        for name, per in m["methods"].items():
            print(f"  {name}: {per['runs']} runs, their estimate / measured CPU "
                  f"{ratio(per['estimate_over_measured_cpu'])}, / job wall time "
                  f"{ratio(per['estimate_over_measured_wall'])}")
        print("  (the CPU misses worker processes that are not the job's children, the "
              "CFD-DEM's LIGGGHTS; the wall time counts a shared machine's waits)")
    return 0


def _cmd_theory(args: argparse.Namespace) -> int:
    _check_theory_args(args)
    try:
        out = _theory_values(args)
    except ArithmeticError as err:  # a value at the edge of its range overflows a closure
        raise ConfigError(
            f"--phi = {args.phi!r}, --restitution = {args.restitution!r}, --re-t0 = "
            f"{args.re_t0!r}, --rho-star = {args.rho_star!r}, --eps-m = {args.eps_m!r}: the "
            f"HCSt and DEM quantities cannot be computed ({type(err).__name__}: {err}); one of "
            "these values is too small or too large") from None
    print(json.dumps(out, indent=2))
    return 0


def _theory_values(args: argparse.Namespace) -> dict[str, Any]:
    """What ``hcsflow theory`` prints: the closures, HCSt coefficients and DEM parameters."""
    from hcsflow.dem import dem_parameters
    from hcsflow.kinetic import hcst

    c = hcst.hcst_coefficients(args.phi, args.restitution, args.re_t0, args.rho_star,
                                 args.k_form, args.eps_m)
    dem = dem_parameters(args.phi, args.restitution)
    return {
        "phi": args.phi, "restitution": args.restitution, "re_t0": args.re_t0,
        "rho_star": args.rho_star, "k_form": args.k_form,
        "chi": hcst.chi(args.phi), "F_star": hcst.beetstra_drag(args.phi, 0.0),
        "R0": hcst.r0(args.phi, args.eps_m, args.k_form),
        "K": hcst.k_coefficient(args.phi, args.k_form),
        "a2": hcst.a2(args.restitution), "A": c.A, "B": c.B,
        "re_t_inf": hcst.frozen_reynolds(args.phi, args.rho_star),
        "t_inf": hcst.frozen_time(args.phi, args.restitution, args.re_t0, args.rho_star,
                                    args.k_form, args.eps_m),
        "dem": dem.as_dict(),
    }


def _cmd_table1(args: argparse.Namespace) -> int:
    from hcsflow._atomic import atomic_path, write_netcdf
    from hcsflow.tables import table1_dataset, table1_frame, table1_summary

    _check_theory_args(args)
    ds = table1_dataset(args.phi, args.restitution, args.re_t0, args.rho_star, args.k_form,
                        args.eps_m)
    df = table1_frame(ds)
    with atomic_path(args.out) as tmp:
        df.to_csv(tmp, index=False, float_format="%.6g")
    if args.netcdf:
        ds.attrs["summary"] = table1_summary(df)
        write_netcdf(ds, args.netcdf)
    print(table1_summary(df))
    print(f"wrote {args.out}" + (f" and {args.netcdf}" if args.netcdf else ""))
    return 0


def _cmd_methods_table(args: argparse.Namespace) -> int:
    import pandas as pd

    from hcsflow._atomic import atomic_path
    from hcsflow.criteria.tables import study_table
    from hcsflow.schema import ConfigError
    from hcsflow.tables import methods_frame, methods_markdown

    summaries = {}
    for path in args.summaries:
        path = Path(path)
        if not path.is_file():
            raise ConfigError(f"--summaries: {path} is not a file")
        study = path.name.removesuffix(study_table("", "summary"))
        summaries[study] = pd.read_csv(path)
    df = methods_frame(summaries)
    with atomic_path(args.out) as tmp:
        df.to_csv(tmp, index=False, float_format="%.6g")
    text = methods_markdown(df)
    if args.markdown:
        with atomic_path(args.markdown) as tmp:
            Path(tmp).write_text(text)
    print(text, end="")
    print(f"wrote {args.out}" + (f" and {args.markdown}" if args.markdown else ""))
    return 0


def _cmd_figure_hcst(args: argparse.Namespace) -> int:
    from hcsflow._atomic import write_netcdf
    from hcsflow.figures import hcst_dataset, plot_hcst

    _check_theory_args(args)
    check_value("t_end", args.t_end, "--t-end")
    ds = hcst_dataset(args.phi, args.restitution, args.re_t0, args.t_end, rho_star=args.rho_star,
                      k_form=args.k_form, eps_m=args.eps_m)
    plot_hcst(ds, args.out)
    if args.netcdf:
        write_netcdf(ds, args.netcdf)
    print("wrote " + ", ".join(map(str, [*args.out, *([args.netcdf] if args.netcdf else [])])))
    return 0


def _cmd_initial(args: argparse.Namespace) -> int:
    from hcsflow.initial import initial_state_dataset, write_initial_state

    check_value("phi", args.phi, "--phi")
    check_value("box_length", args.box_length, "--box-length")
    if args.seed < 0 or args.replicate < 0:
        raise ConfigError("--seed and --replicate must be integers >= 0")
    check_initial_state_arguments(args.phi, args.box_length, args.seed)
    ds = initial_state_dataset(args.phi, args.box_length, args.seed, args.replicate)
    write_initial_state(ds, args.out)
    print(f"wrote {args.out}: {ds.attrs['n_particles']} particles, phi_realised = "
          f"{ds.attrs['phi_realised']:.5f}, seed {args.seed}, replicate {args.replicate} "
          f"(replicate seed {ds.attrs['replicate_seed']})")
    return 0


def _cmd_spectra(args: argparse.Namespace) -> int:
    import numpy as np
    import xarray as xr

    from hcsflow._checks import netcdf_file_problem
    from hcsflow.output import check_variant, read_run
    from hcsflow.spectra import MAX_MODES, mode_ratios, particle_spectra_dataset

    _check_at_least("--rows", args.rows, 1)
    if not 3 <= args.n_modes <= MAX_MODES:  # R2/R3 needs three modes
        raise ConfigError(f"--n-modes = {args.n_modes} is not allowed: it must be an integer in "
                          f"[3, {MAX_MODES}]")
    if not Path(args.file).is_file():
        raise FileNotFoundError(f"file {str(args.file)!r} does not exist")
    problem = netcdf_file_problem(args.file)
    try:
        if problem:
            raise ValueError(problem)
        with xr.open_dataset(args.file, engine="netcdf4") as ds:
            is_state = "position" in ds and "velocity" in ds
            if is_state:
                ds = ds.load()
    except Exception as err:  # the netCDF library's error for a damaged file
        raise ValueError(f"file {str(args.file)!r} is not a readable netCDF file: {err}") from None
    if is_state:
        try:
            box = float(ds.attrs["box_length"])
        except (KeyError, TypeError, ValueError):
            raise ValueError(f"particle file {str(args.file)!r} has no numeric attribute "
                             "'box_length'") from None
        pos, vel = ds["position"].values, ds["velocity"].values
        frames = pos[None] if pos.ndim == 2 else pos
        vframes = vel[None] if vel.ndim == 2 else vel
        times = ds["t_star"].values if "t_star" in ds.coords else [float("nan")] * len(frames)
        print(f"{args.file}: particle state(s), L* = {box:g}, spectrum {args.spectrum}")
        print(f"{'t*':>10} {'R1/R2':>10} {'R2/R3':>10} {'P1/P2':>10}")
        for t, x, v in zip(times, frames, vframes, strict=True):
            r = mode_ratios(particle_spectra_dataset(x, v, box, args.n_modes), args.spectrum)
            print(f"{t:10.4g} {float(r['R1/R2']):10.4f} {float(r['R2/R3']):10.4f} "
                  f"{float(r['P1/P2']):10.4f}")
        return 0
    ds = read_run(args.file)
    check_variant([ds], args.spectrum)
    r = mode_ratios(ds, args.spectrum)
    t = ds["t_star"].values
    print(f"{args.file}: method {ds.attrs.get('method', '?')}, L* = "
          f"{ds.attrs.get('box_length', float('nan')):g}, {t.size} outputs to t* = {t[-1]:g}, "
          f"spectrum {args.spectrum}")
    print(f"{'t*':>10} {'T/T0':>11} {'R1/R2':>10} {'R2/R3':>10} {'P1/P2':>10}")
    step = max(1, t.size // args.rows)
    picks = sorted(set(range(0, t.size, step)) | {t.size - 1})
    for i in picks:
        print(f"{t[i]:10.4g} {float(ds['T_ratio'][i]):11.4e} {float(r['R1/R2'][i]):10.4f} "
              f"{float(r['R2/R3'][i]):10.4f} {float(r['P1/P2'][i]):10.4f}")
    for name in ("R1/R2", "P1/P2"):
        values = r[name].values
        rising = np.nonzero((values[1:] >= 1.0) & (values[:-1] < 1.0))[0]
        if values[0] >= 1.0 and not rising.size:
            when = f"at or above 1 from the first output ({values[0]:.4g}): no onset"
        elif rising.size:
            when = f"first rises to 1 between t* = {t[rising[0]]:g} and {t[rising[0] + 1]:g}"
        else:
            when = "never reaches 1"
        print(f"{name}: max {float(values.max()):.4f}; {when}")
    return 0


def _criteria_options(args: argparse.Namespace) -> dict:
    """The criteria options given on the command line (unset ones keep their defaults)."""
    keys = ("spectrum", "momentum", "ratio_threshold", "time_rule", "replicate_rule",
            "dphi_threshold", "slope_window", "count_initial", "fraction_threshold",
            "confidence", "bootstrap_samples", "bootstrap_seed", "growth_window")
    return {k: getattr(args, k) for k in keys if getattr(args, k) is not None}


def _cmd_criteria(args: argparse.Namespace) -> int:
    from hcsflow.criteria import write_tables
    from hcsflow.output import open_runs, run_paths

    check_value("t_end", args.t_end, "--t-end")
    paths, skipped = run_paths(args.runs)
    if skipped:
        print(f"skipped {len(skipped)} final-state file(s) (*.final.nc: a run's last state, "
              "not a run file)")
    runs = open_runs(paths)
    summary = write_tables(runs, args.sizes_csv, args.summary_csv, netcdf=args.netcdf,
                           replicates_csv=args.replicates_csv, time_csv=args.time_csv,
                           onsets_csv=args.onsets_csv, fractions_csv=args.fractions_csv,
                           with_fraction=args.with_fraction_rule, t_end=args.t_end,
                           **_criteria_options(args))
    for _, summ in summary.iterrows():
        print(f"{summ['method']} phi={summ['phi']:g} e={summ['restitution']:g} "
              f"Re_T0={summ['re_t0']:g}: {summ['message']}")
        print(f"  criterion: {summ['criterion']}")
    if summary["converted_runs"].sum():
        print(f"{int(summary['converted_runs'].sum())} run file(s) were written before the shell "
              "sums and converted on reading (spectra_converted_from)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    from hcsflow.criteria import MOMENTUM_PARTS, REPLICATE_RULES, TIME_RULES
    from hcsflow.spectra import VARIANTS

    parser = argparse.ArgumentParser(
        prog="hcsflow",
        description="Onset of clustering in the gas-solid homogeneous cooling system.",
    )
    parser.add_argument("--version", action="version", version=f"hcsflow {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p_cfg = sub.add_parser("config", help="check a study configuration")
    cfg_sub = p_cfg.add_subparsers(dest="config_command", required=True)
    p_check = cfg_sub.add_parser("check", help="validate a config file against the schema")
    p_check.add_argument("config", nargs="?", default="config.yaml")
    p_check.add_argument("--show", action="store_true", help="print the config with defaults")
    p_check.set_defaults(func=_cmd_config_check)

    p_est = sub.add_parser("estimate", help="cost of a config before anything runs",
                           description="Jobs, core-hours (GPU-hours), peak memory and disk of "
                           "every study of a config, from the measured rates of BENCHMARKS.md.")
    p_est.add_argument("config", nargs="?", default="config.yaml")
    p_est.add_argument("--json", action="store_true", help="print one JSON object")
    p_est.add_argument("--cores", type=int, default=2, help="cores for the wall-time bound")
    p_est.add_argument("--compare", metavar="BENCHMARKS_DIR",
                       help="also sum the CPU time Snakemake's benchmark files recorded there")
    p_est.set_defaults(func=_cmd_estimate)

    p_th = sub.add_parser("theory", help="HCSt coefficients, frozen time and DEM parameters")
    _add_theory_args(p_th, many=False)
    p_th.set_defaults(func=_cmd_theory)

    p_t1 = sub.add_parser("table1", help="Table 1: frozen times against the paper")
    _add_theory_args(p_t1, many=True)
    p_t1.add_argument("--out", type=Path, required=True, help="CSV to write")
    p_t1.add_argument("--netcdf", type=Path, help="netCDF to write as well")
    p_t1.set_defaults(func=_cmd_table1)

    p_mt = sub.add_parser("methods-table",
                          help="the studies' L*_c side by side, per condition and method")
    p_mt.add_argument("--summaries", nargs="+", required=True,
                      help="<study>_critical_size.csv tables of the criteria")
    p_mt.add_argument("--out", required=True, help="CSV, one row per condition and study")
    p_mt.add_argument("--markdown", help="also the Markdown table")
    p_mt.set_defaults(func=_cmd_methods_table)

    p_fig = sub.add_parser("figure", help="draw a figure")
    fig_sub = p_fig.add_subparsers(dest="figure", required=True)
    p_hcst = fig_sub.add_parser("hcst", help="T/T0 against t* from the HCSt closed form")
    _add_theory_args(p_hcst, many=True)
    p_hcst.add_argument("--t-end", type=float, default=1000.0)
    p_hcst.add_argument("--out", type=Path, nargs="+", required=True,
                        help="image files (.png, .svg, .pdf)")
    p_hcst.add_argument("--netcdf", type=Path, help="netCDF of the curves")
    p_hcst.set_defaults(func=_cmd_figure_hcst)
    from hcsflow.figures.cli import register_cli as register_figures

    register_figures(fig_sub)

    p_init = sub.add_parser("initial", help="write the shared initial particle state")
    p_init.add_argument("--phi", type=float, required=True)
    p_init.add_argument("--box-length", type=float, required=True)
    p_init.add_argument("--seed", type=int, required=True, help="study seed")
    p_init.add_argument("--replicate", type=int, default=0)
    p_init.add_argument("--out", type=Path, required=True)
    p_init.set_defaults(func=_cmd_initial)

    p_spec = sub.add_parser("spectra", help="print the mode ratios of a run or particle file")
    p_spec.add_argument("file", type=Path)
    p_spec.add_argument("--n-modes", type=int, default=3)
    p_spec.add_argument("--rows", type=int, default=10, help="time rows to print")
    p_spec.add_argument("--spectrum", choices=list(VARIANTS), default="sum",
                        help="spectrum variant (default: shell sums)")
    p_spec.set_defaults(func=_cmd_spectra)

    p_crit = sub.add_parser(
        "criteria", help="stability and L*_c from run files",
        description="Apply the paper's criteria to run files, by any spectrum variant and rule, "
        "without rerunning. Unset options are the defaults of the config's criteria section "
        "(the paper's rule per method).")
    p_crit.add_argument("runs", nargs="+",
                        help="run files, directories (searched for *.nc below them) or glob "
                        "patterns; final states (*.final.nc) are skipped")
    p_crit.add_argument("--t-end", type=float, default=200.0,
                        help="t* by which (or at which) stability is judged (default 200)")
    p_crit.add_argument("--spectrum", choices=list(VARIANTS), default=None,
                        help="spectrum variant: sum (default, shell sums over round(|n|) = m), "
                        "average (shell averages, the rule before December 2026), floor "
                        "(sums over floor(|n|) = m) or axis")
    p_crit.add_argument("--momentum", choices=list(MOMENTUM_PARTS), default=None,
                        help="momentum spectrum of P1/P2 (default total)")
    p_crit.add_argument("--ratio-threshold", type=float, default=None,
                        help="critical R1/R2 and P1/P2 (default 1)")
    p_crit.add_argument("--time-rule", choices=list(TIME_RULES), default=None,
                        help="by_t_end: reached at or before t_end; at_t_end: at t_end "
                        "(default: the method's paper rule, by_t_end; the TFM's is at_t_end)")
    p_crit.add_argument("--replicate-rule", choices=list(REPLICATE_RULES), default=None,
                        help="any replicate, the replicate mean, or the fraction of replicates "
                        "clustered by t_end (Kaplan-Meier; default: DNS any, CFD-DEM and TFM "
                        "mean)")
    p_crit.add_argument("--dphi-threshold", type=float, default=None,
                        help="TFM: dphi_max must exceed it at t_end (default 0.01)")
    p_crit.add_argument("--slope-window", type=float, default=None,
                        help="TFM: window in t* over which dphi_max must be rising (default 10)")
    p_crit.add_argument("--count-initial", action="store_true", default=None,
                        help="count a ratio at or above the threshold at the first output as an "
                        "onset there (the earlier rule; only to reproduce older tables)")
    p_crit.add_argument("--fraction-threshold", type=float, default=None,
                        help="fraction rule: a size is unstable when the fraction clustered "
                        "reaches it (default 0.5)")
    p_crit.add_argument("--confidence", type=float, default=None,
                        help="level of the bootstrap and growth-rate intervals (default 0.9)")
    p_crit.add_argument("--bootstrap-samples", type=int, default=None,
                        help="bootstrap resamples of the fraction rule's L*_c (default 1000)")
    p_crit.add_argument("--bootstrap-seed", type=int, default=None,
                        help="seed of the bootstrap (default 0)")
    p_crit.add_argument("--growth-window", type=float, default=None,
                        help="width in t* of the growth-rate fit of R1 and P1 (default 50)")
    p_crit.add_argument("--sizes-csv", type=Path, help="per-size table")
    p_crit.add_argument("--summary-csv", type=Path, help="per-condition table (L*_c)")
    p_crit.add_argument("--replicates-csv", type=Path, help="per-run table")
    p_crit.add_argument("--netcdf", type=Path, help="the per-size table as netCDF")
    p_crit.add_argument("--time-csv", type=Path,
                        help="L*_c(t*) from the first output to t_end under the chosen rule "
                        "(columns t_star, critical_size, lower, upper, status, the condition)")
    p_crit.add_argument("--with-fraction-rule", action="store_true",
                        help="--time-csv holds the fraction rule's rows too")
    p_crit.add_argument("--onsets-csv", type=Path,
                        help="onset times of every run, censored where there is none")
    p_crit.add_argument("--fractions-csv", type=Path,
                        help="Kaplan-Meier fraction of replicates past each onset, per size")
    p_crit.set_defaults(func=_cmd_criteria)

    from hcsflow import run

    run.register(sub)
    validate_sub = sub.add_parser("validate", help="run a validation case").add_subparsers(
        dest="check", required=True, metavar="CHECK")
    bench_sub = sub.add_parser("bench", help="run a benchmark").add_subparsers(
        dest="kernel", required=True, metavar="KERNEL")
    for name in BACKENDS:
        BACKENDS[name].register_cli(validate_sub, bench_sub)
    _finite_floats(parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except BrokenPipeError:  # output piped into e.g. `head`
        sys.stderr.close()
        return 0
    except (ConfigError, ValueError, FileNotFoundError) as err:
        if os.environ.get("HCSFLOW_DEBUG"):
            raise
        print(f"hcsflow: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:  # a file that cannot be read or written: not a usage error
        if os.environ.get("HCSFLOW_DEBUG"):
            raise
        print(f"hcsflow: error: {err}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
