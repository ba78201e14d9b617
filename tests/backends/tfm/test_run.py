"""KT-TFM runs (OpenFOAM reactingTwoPhaseEulerFoam): HCSt, particle start, resume, ranks,
divergence.

The default-suite runs use 5^3-6^3 cells and t* <= 5 (a few seconds each); the acceptance
study (HCSt to t* = 20) is marked slow.
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from hcsflow.backends.tfm.case import SOLVER, _time_dirs, write_case
from hcsflow.backends.tfm.closures import solver_units
from hcsflow.backends.tfm.diagnostics import Snapshot, check_snapshot
from hcsflow.backends.tfm.fields import load_initial_fields
from hcsflow.backends.tfm.runner import _run_utility, default_case_dir, run_solver, run_tfm
from hcsflow.backends.tfm.settings import TfmError, TfmSettings
from hcsflow.case import RunCase
from hcsflow.kinetic import hcst
from tests.markers import needs_mpi, needs_openfoam

PHI, E, RE = 0.2, 0.9, 5.0


# --------------------------------------------------------------------------- real runs


@needs_openfoam
def test_uniform_run_follows_gtsh_hcst_and_the_uncorrected_does_not(tmp_path):
    from hcsflow.output import read_run

    case = RunCase(PHI, E, RE, 5.0, 5.0)
    settings = TfmSettings(n_modes=2)
    out = run_tfm(case, settings, tmp_path / "u.nc", initial="uniform", progress=None)
    ds = read_run(out)
    exact = hcst.temperature_ratio(ds["t_star"].values, PHI, E, RE)
    # acceptance target: within 2% of the closed form (measured +0.12% at t* = 5, from the
    # first-order implicit time step dt* = 0.02)
    np.testing.assert_allclose(ds["T_ratio"].values, exact, rtol=0.02)
    assert ds["T_ratio"].sel(t_star=5.0) == pytest.approx(exact[-1], rel=0.02)
    assert np.all(ds["dphi_max"].values < 1e-9)  # uniform stays uniform
    assert not default_case_dir(out).exists()  # removed after success

    uncorrected = run_tfm(case, TfmSettings(n_modes=2, thermal_drag="openfoam"),
                          tmp_path / "o.nc", initial="uniform", progress=None)
    dev = read_run(uncorrected)["T_ratio"].sel(t_star=5.0) / exact[-1] - 1.0
    # OpenFOAM's own 3 beta Theta damps less than R_diss: +7% at t* = 5 (measured), i.e. the
    # correction is what brings the run onto the closed form
    assert dev > 0.03


@needs_openfoam
def test_particle_run_conserves_solids_and_meets_the_contract(tmp_path):
    from hcsflow.output import read_run

    case = RunCase(PHI, E, RE, 6.0, 1.0, seed=11)
    settings = TfmSettings(n_modes=2)
    out = run_tfm(case, settings, tmp_path / "p.nc", initial="particles",
                  case_dir=tmp_path / "case", progress=None)
    ds = read_run(out)
    from hcsflow.snapshot import read_state

    state = read_state(tmp_path / "p.final.nc")  # the last solids field, for the pictures
    assert state.attrs["kind"] == "field" and state.sizes["x"] == 6
    assert state.attrs["t_star"] == pytest.approx(ds.t_star.values[-1], rel=1e-9)
    from hcsflow.placement import n_particles

    realised = n_particles(PHI, 6.0) * np.pi / 6.0 / 6.0**3  # the particles' solids fraction
    assert float(state["phi"].mean()) == pytest.approx(
        realised * (1 + ds["solids_volume_error"].values[-1]), rel=1e-9)
    # acceptance target: solids volume conserved to 1e-6 relative (measured ~1e-9)
    assert np.max(np.abs(ds["solids_volume_error"].values)) < 1e-6
    assert ds["dphi_max"].values[0] > 0.01  # the filtered particle state is not uniform
    assert np.all(np.diff(ds["Theta_mean"].values) < 0)  # cooling
    assert ds.attrs["T_ratio_includes_resolved"] == 0
    assert ds["T_ratio"].values[0] == 1.0
    # Theta0 + T_resolved(0) is the particles' temperature T0 = 1 (kinetic energy kept)
    assert ds["T_total_ratio"].values[0] == pytest.approx(1.0, rel=1e-9)
    assert (tmp_path / "case").is_dir()  # an explicit case directory is kept


@needs_openfoam
def test_resume_after_interruption_gives_the_same_run(tmp_path):
    case = RunCase(PHI, E, RE, 6.0, 1.0, seed=5)
    settings = TfmSettings(n_modes=2, output_interval=0.25)
    full = run_tfm(case, settings, tmp_path / "full.nc", case_dir=tmp_path / "a",
                   progress=None)
    # interrupted copy: the last two output times lost, the one before half written
    shutil.copytree(tmp_path / "a", tmp_path / "b")
    times = _time_dirs(tmp_path / "b")
    for _, p in times[-2:]:
        shutil.rmtree(p)
    half = times[-3][1] / "Theta.particles"
    half.write_bytes(half.read_bytes()[: len(half.read_bytes()) // 2])
    lines: list[str] = []
    resumed = run_tfm(case, settings, tmp_path / "resumed.nc", case_dir=tmp_path / "b",
                      progress=lines.append)
    assert any("resuming" in line and "removed incomplete" in line for line in lines)
    import xarray as xr

    a, b = xr.open_dataset(full), xr.open_dataset(resumed)
    # restart from 12-digit ASCII fields: agreement far below any physical change
    np.testing.assert_allclose(b["T_ratio"].values, a["T_ratio"].values, rtol=1e-7)
    np.testing.assert_allclose(b["dphi_max"].values, a["dphi_max"].values, rtol=1e-6)
    assert b.attrs["resumed"] == 1
    with pytest.raises(ValueError, match="other parameters"):
        run_tfm(RunCase(PHI, 0.8, RE, 6.0, 1.0, seed=5), settings, tmp_path / "c.nc",
                case_dir=tmp_path / "b", progress=None)


@needs_openfoam
@needs_mpi
def test_two_ranks_match_serial(tmp_path):
    case = RunCase(PHI, E, RE, 6.0, 0.5, seed=11)
    settings = TfmSettings(n_modes=2, output_interval=0.25)
    import xarray as xr

    serial = xr.open_dataset(run_tfm(case, settings, tmp_path / "s.nc", progress=None))
    par = xr.open_dataset(run_tfm(case, settings, tmp_path / "p.nc", n_procs=2,
                                  progress=None))
    # domain decomposition changes only the order of sums (measured 1e-11)
    np.testing.assert_allclose(par["T_ratio"].values, serial["T_ratio"].values, rtol=1e-8)
    np.testing.assert_allclose(par["dphi_max"].values, serial["dphi_max"].values, rtol=1e-7)
    assert np.max(np.abs(par["solids_volume_error"].values)) < 1e-6
    assert par.attrs["n_procs"] == 2


@needs_openfoam
def test_divergence_is_reported_and_the_log_kept(tmp_path):
    case = RunCase(PHI, E, RE, 6.0, 0.5, seed=3)
    settings = TfmSettings(n_modes=2)
    fields = load_initial_fields("particles", case, settings)
    fields.theta[2, 2, 2] = -1.0  # sqrt(Theta) of a negative Theta: NaN, trapped (SIGFPE)
    root = tmp_path / "case"
    write_case(root, case, settings, fields)
    _run_utility(["blockMesh"], root, "log.blockMesh")
    with pytest.raises(TfmError, match="SIGFPE"):
        run_solver(root, 1, solver_units(case, settings).time, case.t_end,
                   progress=None)
    assert (root / f"log.{SOLVER}").stat().st_size > 0
    snap = Snapshot(0.0, fields.alpha, fields.velocity, fields.theta)
    assert "negative" in check_snapshot(snap, settings.alpha_max)


# --------------------------------------------------------------------------- slow studies


@pytest.mark.slow
@needs_openfoam
def test_uniform_hcst_to_t20_within_two_percent(tmp_path, hcs_case):
    from hcsflow.output import read_run

    ds = read_run(run_tfm(hcs_case, TfmSettings(), tmp_path / "u.nc", initial="uniform",
                          progress=None))
    for t in (5.0, 10.0, 20.0):
        exact = hcst.temperature_ratio(t, PHI, E, RE)
        # acceptance target 2% (measured +0.12%, +0.14%, +0.15%)
        assert ds["T_ratio"].sel(t_star=t) == pytest.approx(exact, rel=0.02)
