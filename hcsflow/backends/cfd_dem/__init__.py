"""CFD-DEM backend: LIGGGHTS soft spheres coupled in-process to a periodic gas solver.

- :mod:`.liggghts`: the LIGGGHTS C library through ctypes;
- :mod:`.gas`: the volume-averaged gas on a coarse periodic grid and the Beetstra coupling;
- :mod:`.solver`: the coupled time loop, outputs, checkpoints;
- :mod:`.worker`: the child process a run executes in.

``hcsflow run cfd-dem`` (:func:`supervise`) writes the run's spec into a work directory beside
the output (``<out>.work/``), starts the worker, relays its progress and, if LIGGGHTS or the
loop fails, exits non-zero with the tail of LIGGGHTS' log, keeping the work directory (logs and
the last checkpoint). Started again with the same arguments, it resumes from the checkpoint.
"""

from __future__ import annotations

import argparse
import collections
import os
import re
import shutil
import subprocess
import sys
from dataclasses import asdict, fields
from pathlib import Path

from hcsflow.backends.cfd_dem.settings import CFDDEMSettings
from hcsflow.config import (
    ConfigError,
    check_case_arguments,
    check_drag_step,
    check_setting,
    load_schema,
)

# numerical settings offered on the command line, with the defaults of CFDDEMSettings
_CLI_SETTINGS = ("dem_substeps", "cell_size", "skin", "drift_interval", "output_interval",
                 "snapshot_interval", "checkpoint_minutes", "coll_fraction", "thermal_drag",
                 "k_form", "eps_m")
DEFAULTS = {f.name: f.default for f in fields(CFDDEMSettings) if f.name in _CLI_SETTINGS}


# LIGGGHTS' per-run banner and thermo lines: kept out of the run's log (its own log has them)
_CHATTER = re.compile(
    r"^(\s*$|Setting up run|Memory usage|\s+Step\s|Loop time|run \d"
    r"|\s+[-+0-9.e]+(\s+[-+0-9.e]+)*\s*$"
    r"|WARNING: Re-neighbor|WARNING: Resetting)"
)


class SolverFailed(RuntimeError):
    """The worker (LIGGGHTS or the coupled loop) failed; the message holds its log's tail."""


def _tail(path: Path, lines: int = 25) -> str:
    if not path.exists():
        return f"(no {path.name})"
    text = path.read_text(errors="replace").splitlines()
    return "\n".join(text[-lines:])


def supervise(spec, keep_work: bool = False, stream=None) -> Path:
    """Run ``spec`` (a :class:`~.solver.RunSpec`) in a worker process; return the output path.

    Raises :class:`SolverFailed` when the worker exits non-zero, with the tails of the worker's
    output and LIGGGHTS' log; the work directory is kept then.
    """
    stream = stream or sys.stdout
    work = Path(spec.work_dir)
    work.mkdir(parents=True, exist_ok=True)
    spec_path = work / "spec.json"
    spec_path.write_text(spec.to_json())
    worker_log = work / "worker.log"
    cmd = [sys.executable, "-m", "hcsflow.backends.cfd_dem.worker", str(spec_path)]
    # LIGGGHTS prints to the worker's stdout; line buffering (stdbuf) keeps its last words
    # (an ERROR line) even when it aborts the process without flushing its log file
    if spec.n_procs > 1:
        mpirun = shutil.which("mpirun")
        if mpirun is None:
            raise SolverFailed("n_procs > 1 needs mpirun (Debian package openmpi-bin)")
        launcher = [mpirun, "-np", str(spec.n_procs)]
        if hasattr(os, "geteuid") and os.geteuid() == 0:
            launcher.append("--allow-run-as-root")
        if spec.n_procs > (os.cpu_count() or 1):
            launcher.append("--oversubscribe")
        cmd = [*launcher, *cmd]
    stdbuf = shutil.which("stdbuf")
    if stdbuf:
        cmd = [stdbuf, "-oL", "-eL", *cmd]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    recent: collections.deque[str] = collections.deque(maxlen=80)
    with open(worker_log, "a") as log:
        # a process that aborts can leave a torn multi-byte sequence: never fail on decoding
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True, encoding="utf-8", errors="replace", env=env)
        assert proc.stdout is not None
        for line in proc.stdout:
            recent.append(line)
            if _CHATTER.match(line):
                continue
            log.write(line)
            log.flush()
            stream.write(line)
            stream.flush()
        rc = proc.wait()
    if rc != 0:
        tail_path = work / "liggghts.screen.tail"
        tail_path.write_text("".join(recent))
        errors = [ln.rstrip() for ln in recent if "ERROR" in ln]
        raise SolverFailed(
            f"CFD-DEM worker failed with exit code {rc}; work directory kept: {work}\n"
            + (f"LIGGGHTS: {errors[-1]}\n" if errors else "")
            + f"--- worker output (last lines) ---\n{_tail(worker_log)}\n"
            f"--- LIGGGHTS screen output (last lines, also in {tail_path.name}) ---\n"
            + "".join(list(recent)[-25:])
        )
    out = Path(spec.out)
    if spec.vtk_dir and out.exists():
        from hcsflow.backends.cfd_dem.solver import snapshot_path, write_vtk_snapshots

        snaps = snapshot_path(out)
        if snaps.exists():
            for path in write_vtk_snapshots(snaps, Path(spec.vtk_dir)):
                stream.write(f"wrote {path}\n")
    if spec.max_steps is None and not keep_work:
        shutil.rmtree(work, ignore_errors=True)
    return out


def _add_run_parser(run) -> None:
    p = run.add_parser("cfd-dem", help="CFD-DEM: LIGGGHTS + periodic gas (Beetstra drag)",
                       description="One CFD-DEM run of the gas-solid HCS.")
    p.add_argument("--phi", type=float, required=True)
    p.add_argument("--restitution", type=float, required=True)
    p.add_argument("--re-t0", type=float, default=5.0)
    p.add_argument("--rho-star", type=float, default=1000.0)
    p.add_argument("--box-length", type=float, required=True, help="L* = L/d")
    p.add_argument("--t-end", type=float, required=True)
    p.add_argument("--seed", type=int, default=0, help="study seed")
    p.add_argument("--replicate", type=int, default=0)
    p.add_argument("--initial", type=Path, help="shared initial-state netCDF (else from seed)")
    p.add_argument("--granular", action="store_true", help="no gas (rho* -> infinity)")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--work-dir", type=Path, help="default: <out>.work")
    p.add_argument("--vtk-dir", type=Path, help="write a few snapshots as VTK here")
    p.add_argument("--n-modes", type=int, default=3)
    p.add_argument("--momentum-log", action="store_true",
                   help="record the momentum error of every coupling step")
    p.add_argument("--max-steps", type=int, help="stop after this many coupling steps "
                   "(leaves a checkpoint, no output)")
    p.add_argument("--keep-work", action="store_true")
    p.add_argument("--np", type=int, default=1, dest="n_procs",
                   help="MPI ranks for LIGGGHTS (mpirun); the gas is reduced over ranks")
    section = load_schema()["properties"]["cfd_dem"]["properties"]
    for key, default in DEFAULTS.items():
        text = " ".join(section[key].get("description", "").split())
        p.add_argument("--" + key.replace("_", "-"), type=type(default), default=default,
                       help=text.replace("%", "%%") + " (default: %(default)s)")
    p.add_argument("--no-gas-advection", action="store_true")
    p.set_defaults(func=_run_cli)


def _run_cli(args: argparse.Namespace) -> int:
    from hcsflow.backends.cfd_dem.solver import CFDDEMCase, CFDDEMSettings, RunSpec

    check_case_arguments(args)
    if args.box_length <= 2.0:
        raise ConfigError(f"--box-length = {args.box_length} is too small: must be > 2")
    for key in DEFAULTS:  # the ranges of the config's cfd_dem section
        check_setting("cfd_dem", key, getattr(args, key), "--" + key.replace("_", "-"))
    if args.n_procs < 1:
        raise ConfigError(f"--np = {args.n_procs} is not allowed: must be >= 1")
    if args.initial is not None and not args.initial.exists():
        raise ConfigError(f"--initial = {str(args.initial)!r} does not exist")
    case = CFDDEMCase(phi=args.phi, restitution=args.restitution, re_t0=args.re_t0,
                      box_length=args.box_length, t_end=args.t_end, rho_star=args.rho_star,
                      seed=args.seed, replicate=args.replicate, granular=args.granular)
    settings = CFDDEMSettings(**{k: getattr(args, k) for k in DEFAULTS},
                              gas_advection=not args.no_gas_advection)
    if not case.granular:
        check_drag_step(case.phi, case.restitution, case.re_t0, case.rho_star, asdict(settings))
    work = args.work_dir or args.out.with_name(args.out.name + ".work")
    spec = RunSpec(case=case, settings=settings, out=str(args.out), work_dir=str(work),
                   initial=None if args.initial is None else str(args.initial),
                   vtk_dir=None if args.vtk_dir is None else str(args.vtk_dir),
                   n_modes=args.n_modes, momentum_log=args.momentum_log,
                   max_steps=args.max_steps, n_procs=args.n_procs)
    try:
        supervise(spec, keep_work=args.keep_work)
    except SolverFailed as err:
        print(f"hcsflow: error: {err}", file=sys.stderr)
        return 1
    return 0


def register_cli(run, validate, bench) -> None:
    """Add ``run cfd-dem`` and ``validate dem-collision``."""
    from hcsflow.backends.cfd_dem.validate import add_validate_parser

    _add_run_parser(run)
    add_validate_parser(validate)
