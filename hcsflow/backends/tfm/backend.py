"""The KT-TFM method as a :class:`~hcsflow.backends.base.Backend`.

The paper's KT-TFM criterion: ``dphi_max = (max phi_ijk - min phi_ijk)/phi`` greater than 1% and
increasing at ``t* = 200``; ``L*_c`` is the mean of the largest stable and the smallest unstable
size, which are the bounds.

Two solvers, chosen by the setting ``tfm.solver``: ``gtsh`` (the default), the built-in GTSH
two-fluid model of :mod:`hcsflow.backends.tfm.gtsh`, and ``openfoam``, OpenFOAM v1912's
``reactingTwoPhaseEulerFoam`` with the uniform thermal-drag correction
(:mod:`hcsflow.backends.tfm.runner`), kept for comparison. Both write the same run file.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
from typing import Any

from hcsflow.backends.base import Estimate, SolverFailed
from hcsflow.backends.tfm.settings import INITIAL_KINDS, TfmSettings
from hcsflow.case import RunCase
from hcsflow.criteria.rules import DphiCriterion
from hcsflow.kinetic import gtsh, linear_stability
from hcsflow.schema import ConfigError

#: Cell updates per second of one rank of OpenFOAM's solver (BENCHMARKS.md: 1.3-1.55e5), and
#: the start of a run (blockMesh, the case, reading the written times back).
_CELL_UPDATES_PER_S = 1.3e5
_START_SECONDS = 4.0
#: The GTSH solver on one core (scripts/bench_tfm.py on this project's 2-core machines:
#: 1.07e6 cell updates/s at 16^3 cells, BENCHMARKS.md), and its start (the compiled kernels
#: from numba's cache, the initial filter).
_GTSH_CELL_UPDATES_PER_S = 1.0e6
_GTSH_START_SECONDS = 3.0


def r1_growth_rate(attrs: Any, t_star: float) -> float:
    """The GTSH linear theory's growth rate ``d ln R1/dt*`` of a KT-TFM run at HCSt time
    ``t*`` (``sqrt(T0)/d``): twice the quasi-static rate of the solids-fraction amplitude of
    the dominant longitudinal (clustering) mode
    (:func:`hcsflow.kinetic.linear_stability.simulation_growth_rate`, two-fluid gas), the larger of
    the shell's two wavenumbers ``2 pi/L*`` and ``2 pi sqrt(2)/L*`` (``R1`` sums over
    ``round(|n|) = 1``: ``|n| = 1`` and ``sqrt(2)``), with the run's ``e``, ``rho*``,
    ``Re_T0``, ``tfm.eps_m``, ``tfm.k_form`` and ``tfm.gas_stress`` (NaN for a file without
    the first two)."""
    if "tfm.eps_m" not in attrs or "tfm.k_form" not in attrs:
        return math.nan
    params = gtsh.GtshParameters(float(attrs["restitution"]), float(attrs["rho_star"]),
                                 float(attrs["re_t0"]), float(attrs["tfm.eps_m"]),
                                 str(attrs["tfm.k_form"]),
                                 # files from before the setting had MFiX's gas stress
                                 gas_stress=str(attrs.get("tfm.gas_stress", "mfix")))
    k1 = 2.0 * math.pi / float(attrs["box_length"])
    return 2.0 * max(
        linear_stability.simulation_growth_rate(k, t_star, float(attrs["phi"]), params,
                                                "longitudinal", "solids_fraction")
        for k in (k1, math.sqrt(2.0) * k1))


def openfoam_missing(ranks: int = 1) -> list[str]:
    """The OpenFOAM v1912 programs a run of ``tfm.solver = openfoam`` on ``ranks`` ranks needs
    that are not on PATH (``blockMesh``, the solver; with several ranks ``decomposePar``,
    ``reconstructPar`` and ``mpirun``): what the run refuses to start without."""
    import shutil

    from hcsflow.backends.tfm.case import SOLVER

    needed = ["blockMesh", SOLVER, *(["decomposePar", "reconstructPar", "mpirun"]
                                      if ranks > 1 else [])]
    return [name for name in needed if shutil.which(name) is None]


class TfmBackend:
    """The GTSH two-fluid model (:mod:`.gtsh`, ``tfm.solver = gtsh``) or OpenFOAM v1912
    ``reactingTwoPhaseEulerFoam`` with kinetic theory (:mod:`.runner`, ``openfoam``)."""

    name = "tfm"
    title = "KT-TFM (GTSH two-fluid model; or OpenFOAM reactingTwoPhaseEulerFoam)"
    settings_type = TfmSettings
    criterion = DphiCriterion(theory_rate=r1_growth_rate)
    #: ``--initial`` may also name these instead of a file.
    initial_kinds = INITIAL_KINDS

    #: the kind of its final state (hcsflow.snapshot)
    state_kind = "field"
    paper_setup = "one run per size to t* 200 on cells of 1 d (MFiX, GTSH kinetic theory)"

    def resolution(self, settings: Any) -> str:
        solver = "GTSH solver" if settings.solver == "gtsh" else "OpenFOAM"
        return f"cells of {settings.cell_size:g} d ({solver})"

    def check(self, case: RunCase, settings: Any) -> None:
        from hcsflow.backends.tfm.settings import n_cells_per_side

        try:
            n = n_cells_per_side(case.box_length, settings.cell_size)
        except ValueError as err:
            raise ConfigError(str(err)) from None
        if n < 2 * settings.n_modes + 1:
            raise ConfigError(
                f"tfm.n_modes = {settings.n_modes} is too many for box_length = "
                f"{case.box_length:g} with cell_size = {settings.cell_size:g} ({n} cells per "
                f"side): it must be at most {(n - 1) // 2} (n_modes modes need "
                "2 n_modes + 1 cells per side)")

    def ranks(self, case: RunCase, settings: Any, threads: int) -> int:
        """MPI ranks for ``threads``: at most one per two z layers of the grid."""
        n = round(case.box_length / settings.cell_size)
        return max(1, min(int(threads), n // 2))

    def estimate(self, case: RunCase, settings: Any) -> Estimate:
        if settings.solver == "gtsh":
            return self._estimate_gtsh(case, settings)
        cells = (case.box_length / settings.cell_size) ** 3
        steps = case.t_end / settings.time_step + 100  # and the slow start (module doc)
        outputs = case.t_end / settings.output_interval + 1
        return Estimate(
            seconds=_START_SECONDS + cells * steps / _CELL_UPDATES_PER_S,
            mem_mb=int(400 + cells * 0.02), threads=1,
            disk_mb=(outputs * 2e3 + cells * 40) / 1e6 + 0.1,
            work_mb=(outputs * cells * 120) / 1e6 + 0.5,  # the OpenFOAM case's time dirs
            note=f"{cells:.3g} cells x {steps:.3g} steps at {_CELL_UPDATES_PER_S:.2g} "
                 f"cell updates/s, + {_START_SECONDS:g} s")

    def _estimate_gtsh(self, case: RunCase, settings: Any) -> Estimate:
        """Cells x steps at the measured rate. The steps: ``t_end`` over the smallest of the
        largest step ``time_step`` and the diffusion limits ``D h^2/nu`` of the gas,
        ``nu = (4/3) mu_g/(rho_g (1 - phi))``, and of the solids at the case's ``phi`` and
        ``T0`` (the GTSH ``(4/3 eta + lambda)/phi`` and ``kappa/(1.5 phi)``, times 1.3 for the
        cells denser or more dilute than the mean; they fall as ``sqrt(T)``, so the count is an
        upper bound)."""
        from hcsflow.kinetic import gtsh

        h = settings.cell_size
        cells = (case.box_length / h) ** 3
        d = settings.max_diffusion_number
        c = gtsh.coefficients(case.phi, 1.0, gtsh.GtshParameters(
            case.restitution, case.rho_star, case.re_t0, settings.eps_m, settings.k_form))
        nu_s = 1.3 * max(float((4.0 / 3.0 * c.shear_viscosity + c.bulk_viscosity) / case.phi),
                         float(c.conductivity / (1.5 * case.phi)))
        nu_g = 4.0 / 3.0 / (case.re_t0 * (1.0 - case.phi))
        dt = min(settings.time_step, d * h * h / max(nu_s, nu_g))
        steps = case.t_end / dt
        outputs = case.t_end / settings.output_interval + 1
        return Estimate(
            seconds=_GTSH_START_SECONDS + cells * steps / _GTSH_CELL_UPDATES_PER_S,
            mem_mb=int(300 + cells * 3e-3), threads=1,
            disk_mb=(outputs * 2e3 + cells * 40) / 1e6 + 0.1,
            work_mb=cells * 120 / 1e6 + 0.1,  # the checkpoint
            note=f"GTSH solver: {cells:.3g} cells x {steps:.3g} steps at "
                 f"{_GTSH_CELL_UPDATES_PER_S:.2g} cell updates/s, + {_GTSH_START_SECONDS:g} s")

    def add_run_options(self, parser: argparse.ArgumentParser) -> tuple[str, ...]:
        parser.add_argument("--case-dir", type=Path, default=None,
                            help="openfoam solver: the case directory to use and keep (default: "
                                 "hidden, beside --out, removed on success); an existing one is "
                                 "resumed")
        parser.add_argument("--keep-case", action="store_true",
                            help="openfoam solver: keep the default case directory")
        parser.add_argument("--solver-log", type=Path, default=None,
                            help="where to keep the solver log on failure (default "
                                 "<out>.solver.log)")
        return ("case_dir", "keep_case", "solver_log")

    def run(self, case: RunCase, settings: Any, initial: str | os.PathLike[str] | None,
            out: str | os.PathLike[str], *, threads: int = 1,
            case_dir: str | os.PathLike[str] | None = None, keep_case: bool = False,
            solver_log: str | os.PathLike[str] | None = None) -> None:
        """``initial``: an initial-state file, ``"uniform"`` (the HCSt verification case) or
        None / ``"particles"`` (the shared state generated from the case's seed). The GTSH
        solver checkpoints to ``<out>.ckpt.npz`` (resumed by the same run, removed at the end)."""
        from hcsflow.backends.tfm.settings import TfmError

        self.check(case, settings)
        start = "particles" if initial is None else initial
        if settings.solver == "gtsh":
            if case_dir is not None or keep_case:
                raise ValueError("--case-dir and --keep-case belong to tfm.solver = openfoam; "
                                 "the GTSH solver keeps its checkpoint beside --out")
            from hcsflow.backends.tfm.gtsh.run import run_gtsh

            try:
                run_gtsh(case, settings, out, initial=start, solver_log=solver_log,
                         progress=lambda line: print(line, flush=True))
            except TfmError as err:
                raise SolverFailed(f"KT-TFM run failed: {err}") from err
            return
        from hcsflow.backends.tfm.runner import run_tfm

        ranks = self.ranks(case, settings, threads)
        missing = openfoam_missing(ranks)
        if missing:
            raise SolverFailed(f"KT-TFM with tfm.solver = openfoam needs OpenFOAM v1912 "
                               f"(Debian package openfoam): {', '.join(missing)} not on PATH; "
                               "nothing was written")

        try:
            run_tfm(case, settings, out, initial=start,
                    case_dir=case_dir, n_procs=self.ranks(case, settings, threads),
                    keep_case=keep_case, solver_log=solver_log,
                    progress=lambda line: print(line, flush=True))
        except TfmError as err:
            raise SolverFailed(f"KT-TFM run failed: {err}") from err

    def register_cli(self, validate: Any, bench: Any) -> None:
        from hcsflow.backends.tfm.cli import register_cli

        register_cli(validate, bench)


BACKEND = TfmBackend()
