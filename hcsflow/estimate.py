"""What a study costs before anything runs: ``hcsflow estimate CONFIG [--json]``.

Every run of every study is estimated by its method's backend
(:meth:`hcsflow.backends.base.Backend.estimate`, from the rates measured in BENCHMARKS.md);
the small jobs around the runs (one shared initial state per (phi, L*, seed, replicate), the
criteria of each study, Table 1 and the figures) are counted at :data:`SMALL_JOB_SECONDS` each.
Per method and in total: jobs, core-hours (and GPU-hours for DNS on ``cuda``), the largest
memory of one job, the disk the results take, and the largest work space of one run while it
runs (checkpoints, a solver's case). A study whose method can run on more than one device (the
DNS: ``cpu`` or ``cuda``) is also costed on the devices it is not configured for
(``alternatives``), so that the choice can be made before anything runs.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Mapping
from typing import Any

from hcsflow.backends import BACKENDS
from hcsflow.case import RunCase
from hcsflow.config import Case, iter_cases, method_settings

#: CPU seconds of one small job (a Python start, the initial state, a table or figure).
SMALL_JOB_SECONDS = 3.0
#: Bytes of one shared initial state per sphere (two float64 vectors and the file's overhead).
_STATE_BYTES_PER_SPHERE = 60.0
#: The devices a method's ``device`` setting can name.
DEVICES = ("cpu", "cuda")


def _study_settings(cfg: Mapping[str, Any], study: Mapping[str, Any]) -> tuple[Any, Any]:
    """The backend of a study's method and the study's settings of it."""
    backend = BACKENDS[study["method"]]
    return backend, backend.settings_type.from_mapping(method_settings(dict(cfg), study))


def _case_estimates(backend: Any, study: Mapping[str, Any],
                    settings: Any) -> Iterator[tuple[Case, Any]]:
    """Each case of a study with the backend's estimate of one of its runs."""
    for case in iter_cases(study):
        run_case = RunCase(case.phi, case.restitution, case.re_t0, case.box_length,
                           case.t_end, case.rho_star, study["seed"])
        yield case, backend.estimate(run_case, settings)


def _study_cost(backend: Any, study: Mapping[str, Any], settings: Any) -> dict[str, float]:
    """The runs of one study: jobs, core- and GPU-hours, the largest memory, the disk, the
    largest work space and the longest run."""
    cost = {"jobs": 0, "core_hours": 0.0, "gpu_hours": 0.0, "peak_mem_mb": 0, "disk_mb": 0.0,
            "work_mb": 0.0, "longest_run_hours": 0.0}
    for _, est in _case_estimates(backend, study, settings):
        k = study["replicates"]
        cost["jobs"] += k
        cost["core_hours"] += k * est.core_seconds / 3600.0
        cost["gpu_hours"] += k * est.gpu_seconds / 3600.0
        cost["peak_mem_mb"] = max(cost["peak_mem_mb"], est.mem_mb)
        cost["disk_mb"] += k * est.disk_mb
        cost["work_mb"] = max(cost["work_mb"], est.work_mb)
        cost["longest_run_hours"] = max(cost["longest_run_hours"], est.seconds / 3600.0)
    return cost


def _alternatives(backend: Any, study: Mapping[str, Any], settings: Any) -> list[dict]:
    """The study's runs costed on each device it is not configured for (none without one)."""
    device = getattr(settings, "device", None)
    if device is None:
        return []
    out = []
    for other in DEVICES:
        if other != device:
            cost = _study_cost(backend, study, dataclasses.replace(settings, device=other))
            out.append({"study": study["name"], "method": study["method"], "device": other,
                        **cost})
    return out


def estimate_config(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """Per method and in total: ``jobs``, ``core_hours``, ``gpu_hours``, ``peak_mem_mb``,
    ``disk_mb``, and per study the same; ``cfg`` a prepared config (:func:`load_config`)."""
    from hcsflow.placement import n_particles

    methods: dict[str, dict[str, float]] = {}
    studies = []
    alternatives = []
    states: dict[tuple, int] = {}
    for study in cfg["studies"]:
        backend, settings = _study_settings(cfg, study)
        row = {"study": study["name"], "method": study["method"],
               **_study_cost(backend, study, settings)}
        for case in iter_cases(study):
            for rep in range(study["replicates"]):
                states[(case.phi, case.box_length, study["seed"], rep)] = n_particles(
                    case.phi, case.box_length)
        alternatives.extend(_alternatives(backend, study, settings))
        row["jobs"] += 1  # the criteria of the study
        row["core_hours"] += SMALL_JOB_SECONDS / 3600.0
        studies.append(row)
        total = methods.setdefault(study["method"], {"jobs": 0, "core_hours": 0.0,
                                                     "gpu_hours": 0.0, "peak_mem_mb": 0,
                                                     "disk_mb": 0.0, "work_mb": 0.0})
        for key in ("jobs", "core_hours", "gpu_hours", "disk_mb"):
            total[key] += row[key]
        for key in ("peak_mem_mb", "work_mb"):
            total[key] = max(total[key], row[key])
    # Table 1, the HCSt figure, Figs. 1-3, the linear-stability figure, the methods table, a
    # diagnostics figure per condition, a 3D picture per method
    conditions = {(s["name"], c.condition) for s in cfg["studies"] for c in iter_cases(s)}
    small = len(states) + 7 + len(conditions) + len(methods)
    shared = {"jobs": small, "core_hours": small * SMALL_JOB_SECONDS / 3600,
              "gpu_hours": 0.0, "peak_mem_mb": 2000, "work_mb": 0.0,
              "disk_mb": sum(states.values()) * _STATE_BYTES_PER_SPHERE / 1e6 + 1.0}
    everything = [*methods.values(), shared]
    total = {key: sum(m[key] for m in everything)
             for key in ("jobs", "core_hours", "gpu_hours", "disk_mb")}
    for key in ("peak_mem_mb", "work_mb"):
        total[key] = max(m[key] for m in everything)
    return {"methods": methods, "shared": shared, "studies": studies, "total": total,
            "alternatives": alternatives,
            "core_hours": total["core_hours"], "gpu_hours": total["gpu_hours"],
            "note": "from the measured rates of BENCHMARKS.md (hcsflow.backends.*.backend), "
                    "no margin; initial states, criteria, Table 1 and figures at "
                    f"{SMALL_JOB_SECONDS:g} CPU s each"}


def _hours(h: float) -> str:
    if h < 1.0:
        return f"{60.0 * h:.1f} min"
    return f"{h:.1f} h" if h < 1000 else f"{h:.3g} h"


def _size(mb: float) -> str:
    return f"{mb:.1f} MB" if mb < 1e3 else f"{mb / 1e3:.1f} GB"


def format_estimate(est: Mapping[str, Any], cores: int = 2) -> str:
    """The estimate as a table, with the wall time on ``cores`` cores (a lower bound)."""
    lines = [f"{'':24s} {'jobs':>6s} {'core time':>11s} {'GPU time':>10s} {'peak mem':>10s} "
             f"{'results':>11s} {'work space':>11s}"]

    def row(name: str, m: Mapping[str, Any]) -> str:
        gpu = _hours(m["gpu_hours"]) if m["gpu_hours"] else "-"
        return (f"{name:24s} {int(m['jobs']):6d} {_hours(m['core_hours']):>11s} {gpu:>10s} "
                f"{int(m['peak_mem_mb']):>7d} MB {_size(m['disk_mb']):>11s} "
                f"{_size(m['work_mb']):>11s}")

    for study in est["studies"]:
        lines.append(row("  " + study["study"], study))
    for name, m in est["methods"].items():
        lines.append(row(name, m))
    lines.append(row("initial states, figures", est["shared"]))
    lines.append(row("total", est["total"]))
    wall = est["total"]["core_hours"] / max(1, cores)
    longest = max((s["longest_run_hours"] for s in est["studies"]), default=0.0)
    lines.append(f"wall time on {cores} cores: at least {_hours(max(wall, longest))} "
                 f"(longest single run {_hours(longest)}); {est['note']}")
    for alt in est.get("alternatives", ()):
        gpu = f", {_hours(alt['gpu_hours'])} GPU time" if alt["gpu_hours"] else ""
        lines.append(f"  {alt['study']} on {alt['device']} instead: {int(alt['jobs'])} runs, "
                     f"{_hours(alt['core_hours'])} core time{gpu}, longest run "
                     f"{_hours(alt['longest_run_hours'])}")
    return "\n".join(lines)


def measured_runs(cfg: Mapping[str, Any], benchmark_dir: str) -> dict[str, Any]:
    """The runs of ``cfg`` that Snakemake's ``benchmark:`` files under ``benchmark_dir``
    (``<dir>/runs/<method>/<study>/<case>/rep<k>.tsv``, the workflow's layout) have recorded,
    each beside its own estimate: ``runs`` (how many of ``runs_configured`` have a file),
    ``cpu_seconds`` and ``wall_seconds`` measured, ``estimated_cpu_seconds`` of the same runs,
    ``estimate_over_measured_cpu`` and ``estimate_over_measured_wall`` (per method too, in
    ``methods``). Snakemake's ``cpu_time`` misses a run's worker processes that are not its
    children (the CFD-DEM's LIGGGHTS worker, BENCHMARKS.md), and the wall time counts the waits
    of a shared machine; on a quiet machine with a core per job the wall ratio is the one to
    read.

    Only the runs measured are compared, so a study half done reads the same ratio as a
    finished one. A run resumed from a checkpoint records only its last attempt, which makes
    the measured time short; such runs are counted (``resumed``, from the run's log beside
    ``<dir>/../logs`` when it is there) and left out of the ratio."""
    from pathlib import Path

    import pandas as pd

    root = Path(benchmark_dir)
    if not root.is_dir():
        raise FileNotFoundError(f"benchmark directory {benchmark_dir!r} does not exist")
    logs = root.parent / "logs"
    out: dict[str, Any] = {"runs": 0, "runs_configured": 0, "resumed": 0, "cpu_seconds": 0.0,
                           "wall_seconds": 0.0, "estimated_cpu_seconds": 0.0, "methods": {}}
    for study in cfg["studies"]:
        backend, settings = _study_settings(cfg, study)
        per = out["methods"].setdefault(study["method"], {"runs": 0, "cpu_seconds": 0.0,
                                                          "wall_seconds": 0.0,
                                                          "estimated_cpu_seconds": 0.0})
        for case, estimate in _case_estimates(backend, study, settings):
            est = estimate.core_seconds
            for rep in range(study["replicates"]):
                out["runs_configured"] += 1
                tsv = root / f"{case.run_stem(rep)}.tsv"
                if not tsv.is_file():
                    continue
                log = logs / f"{case.run_stem(rep)}.log"
                if log.is_file() and "resumed from checkpoint" in log.read_text(
                        encoding="utf-8", errors="replace"):
                    out["resumed"] += 1
                    continue
                row = pd.read_csv(tsv, sep="\t").iloc[-1]
                for bucket in (out, per):
                    bucket["runs"] += 1
                    bucket["cpu_seconds"] += float(row["cpu_time"])
                    bucket["wall_seconds"] += float(row["s"])
                    bucket["estimated_cpu_seconds"] += est
    for bucket in (out, *out["methods"].values()):
        for key in ("cpu", "wall"):
            bucket[f"estimate_over_measured_{key}"] = (
                bucket["estimated_cpu_seconds"] / bucket[f"{key}_seconds"]
                if bucket[f"{key}_seconds"] > 0 else None)
    if out["runs"] == 0 and out["resumed"] == 0:
        raise FileNotFoundError(f"no benchmark file of this config's runs under "
                                f"{benchmark_dir!r} (expected runs/<method>/<study>/<case>/"
                                "rep<k>.tsv)")
    return out
