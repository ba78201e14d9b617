"""The ``hcsflow figure`` subcommands of the study's figures (``hcst`` is in :mod:`hcsflow.cli`).

``critical-size`` (Figs. 1 and 2), ``critical-size-time`` (``L*_c(t*)``), ``onset-times``
(Fig. 3), ``stability`` (the linear-theory
``L*_c`` against phi), ``diagnostics`` and ``snapshot``;
:func:`register_cli` adds them to the ``figure`` sub-parsers. The figure modules (matplotlib,
pyvista) are imported only when a subcommand runs. Each prints the files it wrote and the
caption; ``--caption`` writes the caption to a text file as well.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def _write_caption(args: argparse.Namespace, result: Any) -> None:
    from hcsflow._atomic import atomic_path

    written = [str(p) for p in result.paths]
    if args.caption is not None:
        with atomic_path(args.caption) as tmp:
            tmp.write_text(result.caption + "\n")
        written.append(str(args.caption))
    print("wrote " + ", ".join(written))
    print(result.caption)


def _cmd_critical_size(args: argparse.Namespace) -> int:
    from hcsflow.figures._common import check_positive_values
    from hcsflow.figures.critical_size import fig1_critical_size_phi, fig2_critical_size_re

    es = check_positive_values("--restitution", args.restitution)
    if args.rho_star is not None:
        check_positive_values("--rho-star", [args.rho_star])
    if args.kind == "phi":
        if args.phi is not None:
            raise ValueError("--phi selects the rows of --kind re; --kind phi shows every phi")
        result = fig1_critical_size_phi(args.summaries, args.out, re_t0=args.re_t0,
                                        restitutions=es, rho_star=args.rho_star, data=args.data)
    else:
        phis = check_positive_values("--phi", args.phi if args.phi is not None else [0.2, 0.3])
        result = fig2_critical_size_re(args.summaries, args.out, phis=phis, restitutions=es,
                                       rho_star=args.rho_star, data=args.data)
    _write_caption(args, result)
    return 0


def _cmd_critical_size_time(args: argparse.Namespace) -> int:
    from hcsflow.figures.critical_size_time import critical_size_time_figure

    result = critical_size_time_figure(args.tables, args.out, data=args.data,
                                       mark_t_star=args.mark_t_star)
    _write_caption(args, result)
    return 0


def _cmd_onset_times(args: argparse.Namespace) -> int:
    from hcsflow.figures.onset_times import fig3_onset_times

    result = fig3_onset_times(args.sizes, args.out, re_t0=args.re_t0, phi=args.phi,
                              restitution=args.restitution, methods=args.methods,
                              rho_star=args.rho_star, data=args.data)
    _write_caption(args, result)
    return 0


def _cmd_stability(args: argparse.Namespace) -> int:
    from hcsflow.figures.stability import DEFAULT_PHIS, linear_stability_figure

    try:
        result = linear_stability_figure(
            args.out, phis=args.phi if args.phi is not None else DEFAULT_PHIS,
            restitutions=args.restitution, t_star=args.t_star, re_t0=args.re_t0,
            rho_star=args.rho_star, gas=args.gas, summaries=args.summaries, data=args.data)
    except (ValueError, ArithmeticError) as err:
        raise ValueError(f"--re-t0 = {args.re_t0:g}, --rho-star = {args.rho_star:g}, --t-star = "
                         f"{args.t_star:g}: the linear theory cannot be evaluated "
                         f"({err})") from None
    _write_caption(args, result)
    return 0


def _cmd_diagnostics(args: argparse.Namespace) -> int:
    from hcsflow.figures.diagnostics import diagnostics
    from hcsflow.output import open_runs

    runs = open_runs(args.runs)
    result = diagnostics(runs, args.out, spectrum=args.spectrum, data=args.data,
                         t_end=args.t_end, growth_window=args.growth_window)
    _write_caption(args, result)
    return 0


def _cmd_snapshot(args: argparse.Namespace) -> int:
    from hcsflow.figures.snapshot import snapshot_picture

    if not (args.radius > 0):
        raise ValueError(f"--radius must be > 0, got {args.radius:g}")
    if not 16 <= args.size <= 16384:
        raise ValueError(f"--size must be an integer in [16, 16384] pixels, got {args.size}")
    result = snapshot_picture(args.state, args.out, args.vtk, radius=args.radius,
                              renderer=args.renderer, window_size=(args.size, args.size))
    _write_caption(args, result)
    return 0


def _outputs(p: argparse.ArgumentParser, data_help: str) -> None:
    p.add_argument("--out", type=Path, nargs="+", required=True,
                   help="image files, written in the format of their suffix (.png, .svg, .pdf)")
    p.add_argument("--data", type=Path, default=None, help=data_help)
    p.add_argument("--caption", type=Path, default=None,
                   help="text file to write the caption to (it is printed as well)")


def register_cli(figure_sub: argparse._SubParsersAction) -> None:
    """Add ``critical-size``, ``critical-size-time``, ``onset-times``, ``stability``,
    ``diagnostics`` and ``snapshot``
    to the ``hcsflow figure`` sub-parsers ``figure_sub``."""
    from hcsflow.spectra import VARIANTS

    p = figure_sub.add_parser(
        "critical-size", help="Figs. 1 and 2: L*_c of every method against phi or Re_T0",
        description="L*_c with its error bars (DNS: L*_c +- error; CFD-DEM, KT-TFM: from the "
        "largest stable to the smallest unstable size) from critical-size tables; arrows mark "
        "conditions with every size stable (up) or unstable (down).")
    p.add_argument("--summaries", type=Path, nargs="+", required=True,
                   help="critical-size tables, results/tables/<study>_critical_size.csv")
    p.add_argument("--kind", choices=["phi", "re"], required=True,
                   help="phi: Fig. 1 (against phi at --re-t0, a panel per --restitution); re: "
                   "Fig. 2 (against Re_T0, a row per --phi, a column per --restitution)")
    p.add_argument("--re-t0", type=float, default=5.0, help="Re_T0 of Fig. 1 (default 5)")
    p.add_argument("--phi", type=float, nargs="+", default=None,
                   help="the rows of Fig. 2 (default 0.2 0.3)")
    p.add_argument("--restitution", type=float, nargs="+", default=[0.9, 0.8],
                   help="the panels, left to right (default 0.9 0.8)")
    p.add_argument("--rho-star", type=float, default=None,
                   help="density ratio to show (default: the tables' only one)")
    _outputs(p, "CSV of the plotted numbers (default: <first --out stem>.csv)")
    p.set_defaults(func=_cmd_critical_size)

    p = figure_sub.add_parser(
        "critical-size-time", help="L*_c against the time t* at which the runs are judged",
        description="L*_c(t*) of every condition (a panel each) and method (a colour each) "
        "from L*_c(t*) tables: the fraction rule with its bootstrap interval, and the "
        "method's own rule with its bounds.")
    p.add_argument("--tables", type=Path, nargs="+", required=True,
                   help="L*_c(t*) tables, results/tables/<study>_critical_size_time.csv")
    p.add_argument("--mark-t-star", type=float, default=200.0,
                   help="decision time to mark (default 200, the paper's)")
    _outputs(p, "CSV of the plotted rows (default: <first --out stem>.csv)")
    p.set_defaults(func=_cmd_critical_size_time)

    p = figure_sub.add_parser(
        "onset-times", help="Fig. 3: t*_vv and t*_c against L* at one condition",
        description="Onset times t*_vv (open) and t*_c (filled) against L*, semi-log, from "
        "stability tables; sizes without an onset (NaN) are not drawn.")
    p.add_argument("--sizes", type=Path, nargs="+", required=True,
                   help="stability tables, results/tables/<study>_stability.csv")
    p.add_argument("--phi", type=float, default=0.3, help="default 0.3")
    p.add_argument("--restitution", type=float, default=0.9, help="default 0.9")
    p.add_argument("--re-t0", type=float, default=5.0, help="default 5")
    p.add_argument("--rho-star", type=float, default=None)
    p.add_argument("--methods", nargs="+", default=["dns", "cfd_dem"],
                   help="methods to draw (default dns cfd_dem)")
    _outputs(p, "CSV of the plotted numbers (default: <first --out stem>.csv)")
    p.set_defaults(func=_cmd_onset_times)

    p = figure_sub.add_parser(
        "stability", help="linear-theory L*_c (vortex, clustering) against phi at t* = 0 and "
        "--t-star", description="Critical sizes L*_c = 2 pi/k_c of the linearised GTSH model "
        "about the HCSt (hcsflow.kinetic.linear_stability) against phi at t* = 0 and --t-star, a "
        "panel per --restitution; optionally the simulated L*_c of critical-size tables. Sizes "
        "with every size stable (inf) or unstable (0) are kept in the table and marked by "
        "triangles.")
    p.add_argument("--phi", type=float, nargs="+", default=None,
                   help="solids fractions (default 0.05 to 0.5 in steps of 0.025)")
    p.add_argument("--restitution", type=float, nargs="+", default=[0.9, 0.8],
                   help="the panels, left to right (default 0.9 0.8)")
    p.add_argument("--t-star", type=float, default=200.0,
                   help="decision time drawn beside t* = 0 (default 200, the paper's)")
    p.add_argument("--re-t0", type=float, default=5.0, help="default 5")
    p.add_argument("--rho-star", type=float, default=1000.0, help="default 1000")
    p.add_argument("--gas", choices=["two_fluid", "at_rest"], default="two_fluid",
                   help="gas model of the linear theory (default two_fluid, the solver's)")
    p.add_argument("--summaries", type=Path, nargs="+", default=None,
                   help="critical-size tables to overlay, results/tables/<study>_critical_size.csv")
    _outputs(p, "netCDF (.nc) or CSV (.csv) of the plotted numbers "
                "(default: <first --out stem>.nc)")
    p.set_defaults(func=_cmd_stability)

    p = figure_sub.add_parser(
        "diagnostics", help="T/T0, R1/R2, P1/P2 (and dphi_max) against t* for one condition",
        description="Every size and replicate of one condition: T/T0 with the HCSt closed form, "
        "the mode ratios (replicate mean and min-max), dphi_max where present.")
    p.add_argument("--runs", type=Path, nargs="+", required=True, help="run files of one condition")
    p.add_argument("--spectrum", choices=list(VARIANTS), default="sum",
                   help="spectrum variant of the ratios (default: shell sums)")
    p.add_argument("--t-end", type=float, default=None,
                   help="decision time of the criteria, where the KT-TFM's growth window ends "
                   "(default: the shortest run's end)")
    p.add_argument("--growth-window", type=float, default=50.0,
                   help="width in t* of the growth-rate fits of R1 (default 50)")
    _outputs(p, "netCDF of the plotted numbers (default: <first --out stem>.nc)")
    p.set_defaults(func=_cmd_diagnostics)

    p = figure_sub.add_parser(
        "snapshot", help="3D picture of a final state and its VTK file (ParaView)",
        description="Particles as spheres coloured by the local solids fraction (centres within "
        "--radius, itself included, times the particle volume over the sphere volume), or the "
        "solids fraction of a field on three slices; rendered off-screen with pyvista.")
    p.add_argument("--state", type=Path, required=True, help="final-state file <run>.final.nc")
    p.add_argument("--out", type=Path, nargs="+", required=True,
                   help="image files (.png, .svg, .pdf)")
    p.add_argument("--vtk", type=Path, default=None,
                   help="VTK file: .vtp (particles) or .vti (field); default beside --out")
    p.add_argument("--radius", type=float, default=1.5,
                   help="radius of the local solids fraction, in d (default 1.5)")
    p.add_argument("--renderer", choices=["auto", "pyvista", "matplotlib"], default="auto",
                   help="auto: pyvista off-screen where it works, else matplotlib")
    p.add_argument("--size", type=int, default=1000, help="rendered image size in pixels")
    p.add_argument("--caption", type=Path, default=None, help="text file for the caption")
    p.set_defaults(func=_cmd_snapshot)
