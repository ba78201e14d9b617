"""The supervising side of a CFD-DEM run: the worker process, its log, its failure.

``supervise(spec)`` writes the run's spec into a work directory beside the output
(``<out>.work/``), starts the worker (:mod:`.worker`, under ``mpirun`` for several ranks), relays
its progress and, if LIGGGHTS or the loop fails, raises :class:`SolverFailed` with the tail of
LIGGGHTS' log, keeping the work directory (logs and the last checkpoint). Started again with the
same spec, the worker resumes from the checkpoint.
"""

from __future__ import annotations

import collections
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

from hcsflow.backends.base import SolverFailed

# LIGGGHTS' per-run banner and thermo lines: kept out of the run's log (its own log has them)
_CHATTER = re.compile(
    r"^(\s*$|Setting up run|Memory usage|\s+Step\s|Loop time|run \d"
    r"|\s+[-+0-9.e]+(\s+[-+0-9.e]+)*\s*$"
    r"|WARNING: Re-neighbor|WARNING: Resetting)"
)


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
    if spec.n_procs == 1:
        # a singleton, not a rank of the SLURM job step it may run in: with the step's SLURM_*
        # variables Open MPI's MPI_Init looks for SLURM's PMI and aborts
        env = {k: v for k, v in env.items() if not k.startswith(("SLURM_", "PMI_", "PMIX_"))}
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


