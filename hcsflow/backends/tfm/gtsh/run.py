"""One GTSH run: initial state, time loop, outputs, progress, checkpoints, resume, run file.

:func:`run_gtsh` starts from the initial fields of :func:`hcsflow.backends.tfm.fields.
load_initial_fields` (the shared particle state filtered onto the grid, or ``uniform``), or
resumes from the checkpoint ``<out>.ckpt.npz`` of an interrupted run with the same fingerprint
(:mod:`.checkpoint`). Times in ``t* = t sqrt(T0)/d``.

The loop advances :class:`.stepping.Stepper` with the step of
:meth:`~.stepping.Stepper.stable_time_step`, shortened so that it lands exactly on the next
event: an output time (``0, output_interval, ...``, and ``t_end``) or a drift-removal time
(multiples of ``drift_interval``, :func:`.state.remove_drift`). A rejected step (``phi`` outside
``(0, alpha_max)``, ``Theta <= 0``, a non-finite value, a pressure solve that does not converge)
is retried with half the step, at most :data:`MAX_HALVINGS` times; then the run fails.

At every output time it records the diagnostics and spectra of the cell fields
(:func:`hcsflow.backends.tfm.diagnostics.snapshot_diagnostics`,
:func:`hcsflow.spectra.field_spectra_dataset`; velocity the cell-centred solids velocity),
checks the state (:func:`~hcsflow.backends.tfm.diagnostics.check_snapshot`), writes a
checkpoint once ``checkpoint_every`` wall seconds have passed, and prints a progress line at most
every ``progress_interval`` wall seconds. Everything it prints also goes to the solver log
(``.<out>.gtsh.log`` beside the run file while it runs).

At the end it writes the final state (:mod:`hcsflow.snapshot`) and then the run file
(:func:`hcsflow.backends.tfm.diagnostics.assemble_run_dataset`, both atomically) and removes the
checkpoint and the log. On failure it raises
:class:`~hcsflow.backends.tfm.settings.TfmError` after copying the log to ``solver_log``
(default ``<out>.solver.log``); no run file or final state is written, the checkpoint of the last
output stays.
"""

from __future__ import annotations

import math
import os
import shutil
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hcsflow.backends.tfm.settings import TfmError, TfmSettings, n_cells_per_side
from hcsflow.case import RunCase

#: Name of the solver in run files and logs.
SOLVER_NAME = "gtsh"
#: How often a rejected step is halved before the run fails.
MAX_HALVINGS = 12
#: The numerical method, for the run file's attributes.
NUMERICS_ATTRS: dict[str, str] = {
    "grid": "periodic cubic cells of side cell_size, staggered (MAC) velocities",
    "convection": "first-order upwind (donor cell); momentum in advective form",
    "time_integration": (
        "first-order semi-implicit: explicit convection, solids pressure, viscous stresses, "
        "conduction and Dufour flux; implicit mean drag (both phases, per face) and gas "
        "pressure; implicit energy sinks (collisional cooling, thermal drag, expansion work)"),
    "pressure_solver": (
        "mixture continuity div(phi u_s + (1 - phi) u_g) = 0 by a pressure projection, "
        "conjugate gradients preconditioned by the FFT inverse of the mean-coefficient operator"),
    "time_step_control": (
        "adaptive: min(time_step, max_courant h/(|u_s| + c_s), max_courant h/|u_g|, "
        "max_diffusion_number h^2/nu_max); rejected steps (phi or Theta out of range) halved"),
    "drift_removal": "mean solids and gas velocity subtracted every drift_interval",
    "gas_stress": ("div(eps_g tau_g), tau_g = mu_g (grad u_g + grad u_g^T - (2/3) div u_g I), "
                   "eps_g = 1 - phi (tfm.gas_stress volume_averaged, the default) or div(tau_g) "
                   "(mfix, MFiX's); the run's choice is the attribute tfm.gas_stress"),
    "kinetic_theory": ("GTSH (Garzo, Tenneti, Subramaniam & Hrenya 2012), hcsflow.kinetic.gtsh; "
                       "every coefficient and gas-solid term with each cell's own phi and Theta"),
    "drag_model": "Beetstra (hcsflow.kinetic.gtsh.mean_drag_beta), slip of the previous step",
    "thermal_drag_model": "2 gamma/m from R_diss(phi, Re_T0 sqrt(Theta)) per cell",
}


def model_constants(case: RunCase, settings: TfmSettings) -> Any:
    """The closures' scalars (:class:`.closures.ModelConstants`) of a case."""
    from hcsflow.backends.tfm.gtsh.closures import ModelConstants, k_form_code

    return ModelConstants(case.restitution, case.rho_star, case.re_t0, settings.eps_m,
                          k_form_code(settings.k_form), bool(settings.neighbour_effect),
                          str(settings.gas_stress))


def numerics(case: RunCase, settings: TfmSettings) -> Any:
    """The numerical choices (:class:`.stepping.Numerics`) of ``settings``."""
    from hcsflow.backends.tfm.gtsh.stepping import Numerics

    return Numerics(h=float(settings.cell_size), cfl=float(settings.max_courant),
                    diffusion_number=float(settings.max_diffusion_number),
                    time_step_max=float(settings.time_step),
                    tolerance=float(settings.pressure_tolerance),
                    alpha_max=float(settings.alpha_max))


def output_times(t_end: float, interval: float) -> list[float]:
    """``0, interval, 2 interval, ...`` below ``t_end``, then ``t_end``."""
    k_max = int(math.ceil(t_end / interval - 1e-9))
    return [min(k * interval, t_end) for k in range(k_max + 1)]


def run_key(case: RunCase, settings: TfmSettings, initial_kind: str) -> str:
    """The fingerprint a checkpoint must match."""
    from hcsflow.provenance import fingerprint

    return fingerprint({"case": asdict(case), "settings": asdict(settings),
                        "initial": initial_kind, "solver": SOLVER_NAME})


def run_attrs(case: RunCase, settings: TfmSettings, initial: str,
              extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """Attributes of a GTSH run file: every parameter, the settings, the numerics."""
    attrs: dict[str, Any] = {
        "method": "tfm",
        "phi": case.phi, "restitution": case.restitution, "re_t0": case.re_t0,
        "rho_star": case.rho_star, "box_length": case.box_length, "seed": int(case.seed),
        "replicate": int(case.replicate), "t_end": case.t_end,
        "initial": initial, "n_procs": 1,
        "n_cells_per_side": n_cells_per_side(case.box_length, settings.cell_size),
        "solver": SOLVER_NAME,
        **NUMERICS_ATTRS,
        "units": "d, rho_s, T0; rho_g = 1/rho_star, mu_g = 1/(rho_star re_t0)",
        "T_ratio_definition": "mass-weighted mean Theta / its initial value Theta0",
        "T_ratio_includes_resolved": 0,
        "T_total_ratio_definition": "(mass-weighted mean Theta + T_resolved)/T0",
        "tfm": dict(asdict(settings)),
    }
    if extra:
        attrs.update(extra)
    return attrs


class _Log:
    """Lines to the solver log and (some of them) to ``progress``."""

    def __init__(self, path: Path, progress: Callable[[str], None] | None) -> None:
        self.path = path
        self.progress = progress
        path.parent.mkdir(parents=True, exist_ok=True)
        self._fh = open(path, "a")  # noqa: SIM115 - closed by close()

    def write(self, line: str, show: bool = False) -> None:
        self._fh.write(line + "\n")
        self._fh.flush()
        if show and self.progress is not None:
            self.progress(line)

    def close(self) -> None:
        self._fh.close()


class StepFailed(RuntimeError):
    """No admissible step could be found (the message says why)."""


@dataclass
class Advance:
    """What :func:`advance_to` did: steps taken, their pressure iterations, the largest
    ``dt |div(mixture flux)|`` of a cell, the last step and the limit that set it."""

    steps: int = 0
    pressure_iterations: int = 0
    divergence_dt: float = 0.0
    last_dt: float = 0.0
    limiter: str = ""


def advance_to(state: Any, stepper: Any, t_next: float,
               log: Callable[[str], None] | None = None) -> tuple[Any, Advance]:
    """Advance ``state`` (:class:`.state.FlowState`) to exactly ``t_next`` with steps of
    :meth:`.stepping.Stepper.stable_time_step`, the last ones evened out so that they land on
    ``t_next``; a rejected step is halved (at most :data:`MAX_HALVINGS` times, then
    :class:`StepFailed`). ``log`` gets a line per rejected step. Returns the new state."""
    from hcsflow.backends.tfm.gtsh.stepping import StepRejected

    done = Advance()
    while state.t_star < t_next:
        clos = stepper.closures(state)
        dt, done.limiter = stepper.stable_time_step(state, clos)
        remaining = t_next - state.t_star
        parts = max(1, int(math.ceil(remaining / dt - 1e-9)))
        dt = remaining / parts
        land = parts == 1
        for _ in range(MAX_HALVINGS + 1):
            try:
                new, info = stepper.step(state, clos, dt)
                break
            except StepRejected as err:
                if log is not None:
                    log(f"tfm (gtsh): step of dt = {dt:.4g} at t* = {state.t_star:.6g} "
                        f"rejected: {err}")
                state.rejected += 1
                dt *= 0.5
                land = False
        else:
            raise StepFailed(f"no admissible step down to dt = {2 * dt:.3g} at t* = "
                             f"{state.t_star:.6g} (see the log)")
        if land:
            new.t_star = t_next
        state = new
        done.steps += 1
        done.pressure_iterations += info.pressure_iterations
        done.divergence_dt = max(done.divergence_dt, info.divergence_dt)
        done.last_dt = dt
    return state, done


def _initial_kind(initial: str | os.PathLike[str]) -> str:
    if str(initial) in ("uniform", "particles"):
        return str(initial)
    return f"file:{Path(initial).name}"


def run_gtsh(case: RunCase, settings: TfmSettings, out: str | os.PathLike[str], *,
             initial: str | os.PathLike[str] = "particles",
             checkpoint: str | os.PathLike[str] | None = None,
             checkpoint_every: float | None = None,
             solver_log: str | os.PathLike[str] | None = None,
             progress: Callable[[str], None] | None = print,
             progress_interval: float = 10.0) -> Path:
    """Run one KT-TFM case with the GTSH solver and write its run file ``out`` (module
    docstring). ``checkpoint`` defaults to ``<out>.ckpt.npz``, ``checkpoint_every`` (wall
    seconds) to ``60 checkpoint_minutes``. Returns ``out``."""
    import xarray as xr

    from hcsflow.backends.tfm.diagnostics import (
        Snapshot,
        assemble_run_dataset,
        check_snapshot,
        snapshot_diagnostics,
        stack_diagnostics,
    )
    from hcsflow.backends.tfm.fields import load_initial_fields
    from hcsflow.backends.tfm.gtsh.checkpoint import (
        checkpoint_path,
        read_checkpoint,
        write_checkpoint,
    )
    from hcsflow.backends.tfm.gtsh.state import initial_state, remove_drift
    from hcsflow.backends.tfm.gtsh.stepping import Stepper
    from hcsflow.output import write_run
    from hcsflow.snapshot import final_state_path
    from hcsflow.spectra import field_spectra_dataset

    out = Path(out)
    n = n_cells_per_side(case.box_length, settings.cell_size)
    if n < 2 * settings.n_modes + 1:
        raise ValueError(f"n_modes = {settings.n_modes} needs at least "
                         f"{2 * settings.n_modes + 1} cells per side, got {n}")
    kind = _initial_kind(initial)
    key = run_key(case, settings, kind)
    ckpt = Path(checkpoint) if checkpoint is not None else checkpoint_path(out)
    every = 60.0 * settings.checkpoint_minutes if checkpoint_every is None else checkpoint_every
    log = _Log(out.with_name(f".{out.name}.gtsh.log"), progress)
    stepper = Stepper(n, model_constants(case, settings), numerics(case, settings))
    rho_g = stepper.rho_g
    times = output_times(case.t_end, settings.output_interval)
    drift = float(settings.drift_interval)
    extra: dict[str, Any] = {"run_digest": key}

    def spectra_values(snap: Snapshot) -> dict[str, list[float]]:
        ds = field_spectra_dataset(snap.alpha, snap.velocity, case.box_length, settings.n_modes)
        return {name: [float(v) for v in ds[name].values] for name in ds.data_vars}

    def snapshot(state: Any) -> Snapshot:
        return Snapshot(state.t_star, state.phi.copy(), state.cell_velocity(),
                        state.theta.copy())

    def fail(why: str) -> TfmError:
        log.write(f"tfm (gtsh): FAILED at t* = {state.t_star:.6g}: {why}")
        log.close()
        target = Path(solver_log) if solver_log is not None else out.with_name(
            out.name + ".solver.log")
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(log.path, target)
        if progress is not None:
            progress(f"tfm (gtsh): run failed; solver log kept at {target}")
        return TfmError(f"the GTSH solver failed at t* = {state.t_star:.4g}: {why}; solver log "
                        f"{target}" + (f", checkpoint of the last output {ckpt}"
                                       if ckpt.exists() else ""))

    series: dict[str, list[Any]] = {"t_star": [], "rows": [], "spectra": [], "solver": []}
    since = {"steps": 0, "iterations": 0, "divergence": 0.0}
    if ckpt.exists():
        state, series = read_checkpoint(ckpt, key)
        extra["resumed"] = 1
        log.write(f"tfm (gtsh): resumed from {ckpt.name} at t* = {state.t_star:.6g}", True)
    else:
        try:
            state = initial_state(load_initial_fields(initial, case, settings))
        except ValueError as err:
            log.close()
            log.path.unlink(missing_ok=True)  # nothing ran: leave nothing beside the run
            raise TfmError(f"the GTSH solver cannot start: {err}") from err
    log.write(f"tfm (gtsh): {n}^3 cells of {settings.cell_size:g} d, phi {case.phi:g}, e "
              f"{case.restitution:g}, Re_T0 {case.re_t0:g}, rho* {case.rho_star:g}, L "
              f"{case.box_length:g} d, to t* {case.t_end:g}, initial {kind}", True)

    def record(state: Any) -> None:
        snap = snapshot(state)
        why = check_snapshot(snap, settings.alpha_max)
        if why is not None:
            raise fail(why)
        mom_s, mom_g = state.mean_momentum(rho_g)
        series["t_star"].append(state.t_star)
        series["rows"].append(snapshot_diagnostics(snap, case))
        series["spectra"].append(spectra_values(snap))
        steps = max(since["steps"], 1)
        series["solver"].append({
            "steps": state.steps, "rejected_steps": state.rejected,
            "pressure_iterations": since["iterations"] / steps,
            "mixture_divergence": since["divergence"],
            "solids_momentum": float(np.linalg.norm(mom_s)),
            "gas_momentum": float(np.linalg.norm(mom_g)),
            "drift_removed_solids": float(np.linalg.norm(state.removed_solids)),
        })
        since.update(steps=0, iterations=0, divergence=0.0)

    if not series["t_star"]:
        record(state)
    i_out = len(series["t_star"])
    i_drift = int(math.floor(state.t_star / drift + 1e-9)) + 1 if drift > 0 else 0
    wall = time.monotonic()
    last_ckpt = wall
    last_line = -math.inf
    t_wall_start = state.t_star
    while i_out < len(times):
        t_out = times[i_out]
        t_drift = i_drift * drift if drift > 0 else math.inf
        t_next = min(t_out, t_drift)
        try:
            state, taken = advance_to(state, stepper, t_next, log.write)
        except StepFailed as err:
            raise fail(str(err)) from None
        dt, limiter = taken.last_dt, taken.limiter
        since["steps"] += taken.steps
        since["iterations"] += taken.pressure_iterations
        since["divergence"] = max(since["divergence"], taken.divergence_dt)
        if t_next == t_drift:
            remove_drift(state, rho_g)
            i_drift += 1
        if t_next == t_out:
            record(state)
            i_out += 1
            now = time.monotonic()
            if now - last_ckpt >= every and i_out < len(times):
                write_checkpoint(ckpt, state, series, key)
                last_ckpt = now
            row = series["rows"][-1]
            line = (f"tfm (gtsh): t* = {state.t_star:.4g} / {case.t_end:g}, T/T0 = "
                    f"{row['Theta_mean'] / series['rows'][0]['Theta_mean']:.5g}, dphi_max = "
                    f"{row['dphi_max']:.4g}, dt = {dt:.3g} ({limiter}), {state.steps} steps")
            elapsed = now - wall
            if elapsed > 0 and state.t_star > t_wall_start:
                rate = (state.t_star - t_wall_start) / elapsed
                line += f", {rate:.3g} t*/s, about {(case.t_end - state.t_star) / rate:.0f} s left"
            show = now - last_line >= progress_interval or i_out == len(times)
            log.write(line, show)
            if show:
                last_line = now
    extra["solver_wall_s"] = time.monotonic() - wall
    extra.update(steps=state.steps, rejected_steps=state.rejected,
                 drift_removed_largest=state.drift_largest)

    diag = stack_diagnostics(series["t_star"], series["rows"])
    template = field_spectra_dataset(state.phi, state.cell_velocity(), case.box_length,
                                     settings.n_modes)
    spectra = xr.concat([template.copy(data={k: np.asarray(v) for k, v in s.items()})
                         for s in series["spectra"]], dim="t_star")
    try:
        ds = assemble_run_dataset(diag, spectra, case, settings, run_attrs(case, settings, kind),
                                  extra, final_state=final_state_path(out),
                                  last=snapshot(state))
        solver_series = {
            "steps": ("1", "time steps since t* = 0"),
            "rejected_steps": ("1", "rejected (halved) steps since t* = 0"),
            "pressure_iterations": ("1", "mean pressure iterations per step since the last "
                                    "output"),
            "mixture_divergence": ("1", "largest dt |div(phi u_s + (1 - phi) u_g)| of a cell "
                                   "since the last output"),
            "solids_momentum": ("rho_s sqrt(T0)", "|mean solids momentum per unit volume|"),
            "gas_momentum": ("rho_s sqrt(T0)", "|mean gas momentum per unit volume|"),
            "drift_removed_solids": ("rho_s sqrt(T0)", "|solids momentum per unit volume "
                                     "removed by drift removal so far|"),
        }
        for name, (unit, long_name) in solver_series.items():
            ds[name] = ("t_star", np.array([s[name] for s in series["solver"]]),
                        {"units": unit, "long_name": long_name})
        write_run(ds, out)
    except (ValueError, OSError) as err:
        raise fail(f"writing the run file: {err}") from err
    log.write(f"tfm (gtsh): done, {state.steps} steps, {extra['solver_wall_s']:.1f} s")
    log.close()
    log.path.unlink()
    if ckpt.exists():
        ckpt.unlink()
    return out
