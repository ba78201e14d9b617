"""The CFD-DEM method as a :class:`~hcsflow.backends.base.Backend`.

The paper's CFD-DEM criterion: ten replicates, the replicate-mean ``mean(R1)/mean(R2)`` at every
time; a size is unstable if it reaches 1 at or before ``t* = 200``; ``L*_c`` is the mean of the
largest stable and the smallest unstable size, which are the bounds.
"""

from __future__ import annotations

import argparse
import os
from dataclasses import asdict
from pathlib import Path
from typing import Any

from hcsflow.backends.base import Estimate, SolverFailed
from hcsflow.backends.cfd_dem.gas import grid_cells
from hcsflow.backends.cfd_dem.settings import CFDDEMCase, CFDDEMSettings
from hcsflow.case import RunCase
from hcsflow.criteria.rules import RatioCriterion
from hcsflow.dem import dem_parameters, drag_step_ratio
from hcsflow.placement import n_particles
from hcsflow.schema import ConfigError

#: Particle-steps per second of one coupled run on one core, gas coupling and pressure force
#: included (BENCHMARKS.md: 1.3-1.75e7 at L* 20, phi 0.3), and the start of a run (LIGGGHTS,
#: the worker process, the output).
_PARTICLE_STEPS_PER_S = 1.5e7
_START_SECONDS = 2.0
#: Seconds per gas cell and coupling step of the gas solve (``PeriodicGas.couple``: FFTs and
#: cell passes), by kernel: the Gaussian filters seven more fields through FFTs. Measured as
#: CPU time of ``couple`` on one core at L* 32-36, cells of 1-2 d (the trilinear kernel
#: 1.5-2.5e-7, the Gaussian 3.4-4.7e-7 where the cells per side factor into small primes).
#: At the default cells of 2 d it is under a tenth of the particle term above, which was
#: measured with it included; with finer cells it dominates.
_GAS_SECONDS_PER_CELL_STEP = {"trilinear": 2.0e-7, "cell": 2.0e-7, "gaussian": 4.0e-7}


#: Largest CFD-DEM coupling step allowed, as a fraction of a particle's drag relaxation time.
MAX_DRAG_STEP = 0.2


def check_drag_step(phi: float, restitution: float, re_t0: float, rho_star: float,
                    settings: dict[str, Any], where: str = "") -> None:
    """ConfigError unless the CFD-DEM coupling step is at most :data:`MAX_DRAG_STEP` of a
    particle's drag relaxation time (:func:`hcsflow.dem.drag_step_ratio`; the margin of 5
    is for denser spots, whose drag is larger). ``settings``: the ``cfd_dem`` section."""
    ratio = drag_step_ratio(
        phi, restitution, re_t0, rho_star, coll_fraction=settings["coll_fraction"],
        thermal_drag=settings["thermal_drag"] == "wylie", k_form=settings["k_form"],
        eps_m=settings["eps_m"])
    if ratio > MAX_DRAG_STEP:
        raise ConfigError(
            f"{where}CFD-DEM at phi = {phi:g}, rho_star = {rho_star:g}, re_t0 = {re_t0:g}: the "
            f"coupling step is {ratio:.3g} of a particle's drag relaxation time, above "
            f"{MAX_DRAG_STEP:g}; the drag is explicit on the particles and would be inaccurate "
            f"or unstable. Raise rho_star or re_t0, or shorten the step (raise cfd_dem."
            f"coll_fraction, in [2, 1000])")


class CfdDemBackend:
    """LIGGGHTS soft spheres coupled in-process to a volume-averaged gas on a periodic grid."""

    name = "cfd_dem"
    title = "CFD-DEM: LIGGGHTS + periodic gas (Beetstra drag)"
    settings_type = CFDDEMSettings
    criterion = RatioCriterion(
        paper_rules={"time_rule": "by_t_end", "replicate_rule": "mean"},
        error_convention="bounds",
    )

    #: the kind of its final state (hcsflow.snapshot)
    state_kind = "particles"
    paper_setup = "10 replicates to t* 200 (MFiX-DEM; its gas grid is not stated)"

    def resolution(self, settings: Any) -> str:
        return f"gas cells of {settings.cell_size:g} d"

    def check(self, case: RunCase, settings: Any) -> None:
        if case.box_length <= 2.0:
            raise ConfigError(f"box_length = {case.box_length:g} is too small for CFD-DEM: "
                              "must be > 2")
        if settings.kernel == "gaussian" and settings.thermal_drag != "none":
            raise ConfigError(f"cfd_dem.kernel = 'gaussian' does not work with "
                              f"cfd_dem.thermal_drag = {settings.thermal_drag!r}: choose "
                              "kernel 'trilinear' or thermal_drag 'none'")
        if not getattr(case, "granular", False):
            check_drag_step(case.phi, case.restitution, case.re_t0, case.rho_star,
                            settings.as_dict())

    def estimate(self, case: RunCase, settings: Any) -> Estimate:
        dem = dem_parameters(case.phi, case.restitution, coll_fraction=settings.coll_fraction,
                             dem_substeps=settings.dem_substeps)
        n = n_particles(case.phi, case.box_length)
        work = n * case.t_end / dem.dt_dem
        cells = 0 if getattr(case, "granular", False) else grid_cells(
            case.box_length, settings.cell_size) ** 3
        coupling_steps = case.t_end / dem.dt_cfd
        per_cell_step = _GAS_SECONDS_PER_CELL_STEP[settings.kernel]
        gas = cells * coupling_steps * per_cell_step
        outputs = case.t_end / settings.output_interval + 1
        return Estimate(
            seconds=_START_SECONDS + work / _PARTICLE_STEPS_PER_S + gas,
            mem_mb=500 + n // 200 + cells * 2000 // 2**20,  # 1.3-1.8 kB a cell measured
            threads=1, disk_mb=(outputs * 2e3 + n * 100) / 1e6 + 0.1,
            work_mb=n * 300 / 1e6 + cells * 48 / 1e6 + 1.0,  # spec, logs, checkpoint (j, grad p)
            note=f"{n} spheres x {case.t_end / dem.dt_dem:.3g} DEM steps at "
                 f"{_PARTICLE_STEPS_PER_S:.2g} particle-steps/s, + {cells} gas cells x "
                 f"{coupling_steps:.3g} coupling steps at {per_cell_step:.2g} s, + "
                 f"{_START_SECONDS:g} s")

    def add_run_options(self, parser: argparse.ArgumentParser) -> tuple[str, ...]:
        parser.add_argument("--granular", action="store_true", help="no gas (rho* -> infinity)")
        parser.add_argument("--work-dir", type=Path, help="default: <out>.work")
        parser.add_argument("--vtk-dir", type=Path, help="write a few snapshots as VTK here")
        parser.add_argument("--n-modes", type=int, default=3)
        parser.add_argument("--momentum-log", action="store_true",
                            help="record the momentum error of every coupling step")
        parser.add_argument("--max-steps", type=int, help="stop after this many coupling steps "
                            "(leaves a checkpoint, no output)")
        parser.add_argument("--keep-work", action="store_true")
        return ("granular", "work_dir", "vtk_dir", "n_modes", "momentum_log", "max_steps",
                "keep_work")

    def run(self, case: RunCase, settings: Any, initial: str | os.PathLike[str] | None,
            out: str | os.PathLike[str], *, threads: int = 1, granular: bool = False,
            work_dir: str | os.PathLike[str] | None = None,
            vtk_dir: str | os.PathLike[str] | None = None, n_modes: int = 3,
            momentum_log: bool = False, max_steps: int | None = None,
            keep_work: bool = False) -> None:
        """Run in a supervised worker on ``threads`` MPI ranks (:mod:`.supervisor`)."""
        from hcsflow.backends.cfd_dem.liggghts import LiggghtsError, check_library
        from hcsflow.backends.cfd_dem.solver import RunSpec
        from hcsflow.backends.cfd_dem.supervisor import supervise
        from hcsflow.initial import load_state
        from hcsflow.spectra import MAX_MODES

        if not 2 <= n_modes <= MAX_MODES:
            raise ConfigError(f"--n-modes = {n_modes} is not allowed: it must be an integer in "
                              f"[2, {MAX_MODES}]")
        if max_steps is not None and max_steps < 1:
            raise ConfigError(f"--max-steps = {max_steps} is not allowed: it must be >= 1")
        try:  # before anything is written: a missing LIGGGHTS is named, not found in a worker
            check_library()
        except LiggghtsError as err:
            raise SolverFailed(f"CFD-DEM cannot start: {err}") from None
        physical = {k: v for k, v in asdict(case).items() if k != "granular"}
        dem_case = CFDDEMCase(**physical, granular=granular or getattr(case, "granular", False))
        self.check(dem_case, settings)
        if initial is not None:  # refuse the state of another case before the worker starts
            load_state(case.phi, case.box_length, case.seed, case.replicate, initial)
        work = work_dir or Path(out).with_name(Path(out).name + ".work")
        spec = RunSpec(case=dem_case, settings=settings, out=str(out), work_dir=str(work),
                       initial=None if initial is None else str(initial),
                       vtk_dir=None if vtk_dir is None else str(vtk_dir),
                       n_modes=n_modes, momentum_log=momentum_log, max_steps=max_steps,
                       n_procs=threads)
        supervise(spec, keep_work=keep_work)

    def register_cli(self, validate: Any, bench: Any) -> None:
        from hcsflow.backends.cfd_dem import modes
        from hcsflow.backends.cfd_dem.validate import add_validate_parser

        add_validate_parser(validate)
        modes.add_validate_parser(validate)


BACKEND = CfdDemBackend()
