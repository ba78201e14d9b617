"""Diagnostics of a KT-TFM run and its run file (both solvers); the OpenFOAM case's written times.

Read from the written time directories every ``output_interval`` in ``t*``
(:func:`output_snapshots`; fields made nondimensional: velocity in ``sqrt(T0)``, Theta in
``T0``) and checked for divergence (:func:`check_snapshot`: NaN, ``Theta < 0``, alpha outside
``[0, alpha_max]``). :func:`diagnostics` gives ``dphi_max = (max alpha - min alpha)/phi``, the
solids-mass-weighted mean ``Theta``, the resolved fluctuation energy ``T_resolved =
sum(alpha |U - U_mean|^2)/(3 sum alpha)``, the total solids volume, and
:func:`run_dataset_from_case` adds the field spectra
(:func:`hcsflow.spectra.field_spectra_dataset`).
:func:`snapshot_diagnostics` and :func:`stack_diagnostics` are the same per output time (the
built-in GTSH solver, :mod:`hcsflow.backends.tfm.gtsh`, records them as it runs), and
:func:`assemble_run_dataset` builds the run file of either solver.
In the run file (:mod:`hcsflow.output`) ``T_ratio = <Theta>/Theta0`` (``Theta0`` its initial
value, without the resolved energy: attribute ``T_ratio_includes_resolved = 0``) and
``T_total_ratio = (<Theta> + T_resolved)/T0`` is recorded beside it, with ``T_theory`` the GTSH
HCSt closed form (:func:`hcsflow.kinetic.hcst.temperature_ratio`) and the attributes of
:func:`run_attrs`.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hcsflow.backends.tfm.case import FOAM_VERSION, SOLVER, _time_dirs
from hcsflow.backends.tfm.closures import solver_units
from hcsflow.backends.tfm.fields import mean_theta, resolved_temperature
from hcsflow.backends.tfm.foam_io import read_internal_field, to_grid
from hcsflow.backends.tfm.settings import TfmError, TfmSettings, n_cells_per_side
from hcsflow.case import RunCase

#: Fields of a time directory that the diagnostics read.
DIAGNOSTIC_FIELDS = ("alpha.particles", "U.particles", "Theta.particles")


@dataclass
class Snapshot:
    """Fields of one written time, nondimensional, on the ``[i, j, k]`` grid."""

    t_star: float
    alpha: NDArray[np.float64]
    velocity: NDArray[np.float64]
    theta: NDArray[np.float64]


def read_snapshot(time_dir: str | os.PathLike[str], n_cells: int, t_star: float,
                  units: Any) -> Snapshot:
    """Read ``alpha.particles``, ``U.particles`` and ``Theta.particles`` of a time directory."""
    d = Path(time_dir)
    n3 = n_cells**3
    alpha = to_grid(read_internal_field(d / "alpha.particles", n3), n_cells)
    vel = to_grid(read_internal_field(d / "U.particles", n3), n_cells) / units.velocity
    theta = to_grid(read_internal_field(d / "Theta.particles", n3), n_cells) / units.temperature
    return Snapshot(t_star, alpha, vel, theta)


def check_snapshot(snap: Snapshot, alpha_max: float) -> str | None:
    """Why ``snap`` shows divergence (NaN, ``Theta < 0``, alpha outside ``[0, alpha_max]``),
    or None."""
    for name, arr in (("alpha.particles", snap.alpha), ("U.particles", snap.velocity),
                      ("Theta.particles", snap.theta)):
        n_bad = int(np.sum(~np.isfinite(arr)))
        if n_bad:
            return f"{name} has {n_bad} NaN/inf value(s) at t* = {snap.t_star:.4g}"
    if np.min(snap.theta) < 0.0:
        return (f"Theta.particles is negative (min {np.min(snap.theta):.3g} T0) at t* = "
                f"{snap.t_star:.4g}")
    if np.min(snap.alpha) < 0.0 or np.max(snap.alpha) > alpha_max:
        return (f"alpha.particles left [0, {alpha_max}] (min {np.min(snap.alpha):.4g}, max "
                f"{np.max(snap.alpha):.4g}) at t* = {snap.t_star:.4g}")
    return None


def output_snapshots(case_dir: str | os.PathLike[str], case: RunCase, settings: TfmSettings
                     ) -> list[Snapshot]:
    """The snapshots at the output times ``0, dt_out, 2 dt_out, ... <= t_end`` (other written
    times, if any, are skipped)."""
    root = Path(case_dir)
    units = solver_units(case, settings)
    n = n_cells_per_side(case.box_length, settings.cell_size)
    snaps = []
    for t, p in _time_dirs(root):
        t_star = t / units.time
        k = round(t_star / settings.output_interval)
        if abs(t_star - k * settings.output_interval) > 1e-6 * settings.output_interval:
            continue
        if t_star > case.t_end * (1 + 1e-9):
            continue
        snaps.append(read_snapshot(p, n, k * settings.output_interval, units))
    return snaps


def snapshot_diagnostics(snap: Snapshot, case: RunCase) -> dict[str, float]:
    """The diagnostics of one snapshot (nondimensional): mass-weighted mean ``Theta``, the
    resolved fluctuation energy, ``dphi_max``, the largest and smallest ``alpha`` and the total
    solids volume in cell units ``sum(alpha)``."""
    return {
        "Theta_mean": mean_theta(snap.alpha, snap.theta),
        "T_resolved": resolved_temperature(snap.alpha, snap.velocity),
        "dphi_max": float((snap.alpha.max() - snap.alpha.min()) / case.phi),
        "alpha_max": float(snap.alpha.max()),
        "alpha_min": float(snap.alpha.min()),
        "solids_volume": float(np.sum(snap.alpha)),
    }


def stack_diagnostics(t_star: Sequence[float], rows: Sequence[Mapping[str, float]]
                      ) -> dict[str, NDArray[np.float64]]:
    """Time series of :func:`snapshot_diagnostics` rows; the solids volume becomes
    ``solids_volume_error``, relative to the first row."""
    keys = ("Theta_mean", "T_resolved", "dphi_max", "alpha_max", "alpha_min")
    volume = np.array([r["solids_volume"] for r in rows])
    out = {"t_star": np.asarray(t_star, dtype=float)}
    out.update({k: np.array([r[k] for r in rows]) for k in keys})
    out["solids_volume_error"] = volume / volume[0] - 1.0
    return out


def diagnostics(snaps: Sequence[Snapshot], case: RunCase, settings: TfmSettings
                ) -> dict[str, NDArray[np.float64]]:
    """Time series of the diagnostics (nondimensional) from the snapshots."""
    return stack_diagnostics([s.t_star for s in snaps],
                             [snapshot_diagnostics(s, case) for s in snaps])


def run_attrs(case: RunCase, settings: TfmSettings, initial: str, n_procs: int,
              extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Attributes of a run file: every parameter, the settings and the model description."""
    units = solver_units(case, settings)
    n = n_cells_per_side(case.box_length, settings.cell_size)
    attrs: dict[str, Any] = {
        "method": "tfm",
        "phi": case.phi, "restitution": case.restitution, "re_t0": case.re_t0,
        "rho_star": case.rho_star, "box_length": case.box_length, "seed": int(case.seed),
        "replicate": int(case.replicate), "t_end": case.t_end,
        "initial": initial, "n_procs": int(n_procs), "n_cells_per_side": n,
        "solver": SOLVER, "version_openfoam": FOAM_VERSION,
        "drag_model": "Beetstra", "kinetic_theory": "kineticTheory, equilibrium off",
        "friction": "off (alphaMinFriction = alphaMax)",
        "T_ratio_definition": "mass-weighted mean Theta / its initial value Theta0",
        "T_ratio_includes_resolved": 0,
        "T_total_ratio_definition": "(mass-weighted mean Theta + T_resolved)/T0",
        "si_time_unit_s": units.time, "si_velocity_unit_m_s": units.velocity,
        "si_solid_density": units.density,
        "tfm": {k: v for k, v in asdict(settings).items()},
    }
    if extra:
        attrs.update(extra)
    return attrs


def run_dataset_from_case(case_dir: str | os.PathLike[str], case: RunCase,
                          settings: TfmSettings, initial: str, n_procs: int = 1,
                          extra_attrs: Mapping[str, Any] | None = None,
                          final_state: str | os.PathLike[str] | None = None):  # -> xr.Dataset
    """Read the written times of a finished case into the run-output contract.

    ``final_state``: also write the last written time there as a ``field`` state
    (:mod:`hcsflow.snapshot`: solids fraction and solids velocity on the cell centres).
    """
    import xarray as xr

    from hcsflow.spectra import field_spectra_dataset

    snaps = output_snapshots(case_dir, case, settings)
    if len(snaps) < 2:
        raise TfmError(f"case {case_dir} has {len(snaps)} output time(s); need at least 2")
    for s in snaps:
        why = check_snapshot(s, settings.alpha_max)
        if why is not None:
            raise TfmError(f"the run diverged: {why} (case {case_dir})")
    diag = diagnostics(snaps, case, settings)
    spectra = xr.concat(
        [field_spectra_dataset(s.alpha, s.velocity, case.box_length, settings.n_modes)
         for s in snaps], dim="t_star")
    last = snaps[-1]
    return assemble_run_dataset(diag, spectra, case, settings,
                                run_attrs(case, settings, initial, n_procs), extra_attrs,
                                final_state=final_state, last=last)


def assemble_run_dataset(diag: Mapping[str, NDArray[np.float64]], spectra: Any, case: RunCase,
                         settings: TfmSettings, attrs: Mapping[str, Any],
                         extra_attrs: Mapping[str, Any] | None = None, *,
                         final_state: str | os.PathLike[str] | None = None,
                         last: Snapshot | None = None):  # -> xr.Dataset
    """The run-output contract of a KT-TFM run, from its diagnostics (:func:`diagnostics` or
    :func:`stack_diagnostics`) and spectra (``t_star``, ``mode``; one
    :func:`hcsflow.spectra.field_spectra_dataset` per output time, concatenated).

    ``T_ratio = Theta_mean/Theta0`` (``Theta0`` its first value, an attribute), the extra
    series (``Theta_mean``, ``T_resolved``, ``alpha_max``, ``alpha_min``,
    ``solids_volume_error``, ``T_total_ratio``) and ``T_theory``; attributes ``attrs`` then
    ``Theta0`` then ``extra_attrs``. ``final_state``: also write ``last`` there as a ``field``
    state (:mod:`hcsflow.snapshot`).
    """
    from hcsflow.output import run_dataset

    spectra = spectra.drop_vars([v for v in spectra.coords if v not in ("mode",)])
    theta0 = diag["Theta_mean"][0]
    all_attrs = dict(attrs)
    all_attrs.update({"Theta0": theta0, **(extra_attrs or {})})
    ds = run_dataset(diag["t_star"], diag["Theta_mean"] / theta0, spectra,
                     dphi_max=diag["dphi_max"], attrs=all_attrs)
    extra = {
        "Theta_mean": ("T0", "solids mass-weighted mean Theta"),
        "T_resolved": ("T0", "resolved fluctuation energy sum(alpha |U - U_m|^2)/(3 sum alpha)"),
        "alpha_max": ("1", "largest cell solids fraction"),
        "alpha_min": ("1", "smallest cell solids fraction"),
        "solids_volume_error": ("1", "total solids volume relative to t* = 0, minus 1"),
    }
    for name, (unit, long_name) in extra.items():
        ds[name] = ("t_star", diag[name], {"units": unit, "long_name": long_name})
    ds["T_total_ratio"] = ("t_star", diag["Theta_mean"] + diag["T_resolved"],
                           {"units": "1", "long_name": "(mean Theta + T_resolved)/T0"})
    ds["T_theory"] = ("t_star", _theory_curve(diag["t_star"], case, settings),
                      {"units": "1", "long_name": "GTSH HCSt closed form T/T0"})
    if final_state is not None:
        from hcsflow.snapshot import field_state, write_state

        if last is None:
            raise ValueError("final_state needs the last snapshot")
        params = {k: ds.attrs[k] for k in ("method", "phi", "restitution", "re_t0", "rho_star",
                                           "seed", "replicate", "t_end")}
        write_state(field_state(last.alpha, last.velocity, case.box_length, last.t_star,
                                params), final_state)
    return ds


def _theory_curve(t: NDArray[np.float64], case: RunCase, settings: TfmSettings
                  ) -> NDArray[np.float64]:
    from hcsflow.kinetic import hcst

    return np.asarray(hcst.temperature_ratio(t, case.phi, case.restitution, case.re_t0,
                                               case.rho_star, settings.k_form,  # type: ignore
                                               settings.eps_m), dtype=float)

