"""KT-TFM backend (OpenFOAM reactingTwoPhaseEulerFoam): case, correction, runs, diagnostics.

The default-suite runs use 5^3-6^3 cells and t* <= 5 (a few seconds each); the acceptance
studies (HCSt to t* = 20, the clustering case on two grids) are marked slow.
"""

from __future__ import annotations

import math
import shutil
import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from hcsflow import theory
from hcsflow.backends import tfm
from hcsflow.case import RunCase

needs_openfoam = pytest.mark.skipif(
    shutil.which(tfm.SOLVER) is None or shutil.which("blockMesh") is None,
    reason="OpenFOAM v1912 (reactingTwoPhaseEulerFoam, blockMesh) is not installed",
)
needs_mpi = pytest.mark.skipif(shutil.which("mpirun") is None, reason="mpirun not installed")

PHI, E, RE = 0.2, 0.9, 5.0


# --------------------------------------------------------------------------- no solver needed


def test_schedule_segment_means_are_exact_averages_of_sqrt_y():
    case = RunCase(PHI, E, RE, 8.0, 20.0)
    settings = tfm.TfmSettings()
    segments = tfm.thermal_drag_schedule(case, settings)
    assert segments[0].t_start == 0.0 and segments[-1].t_stop == case.t_end
    coef = theory.hcst_coefficients(PHI, E, RE)
    k = float(theory.k_coefficient(PHI))
    inertial = 36.0 * k / 1000.0 + tfm.openfoam_collision_coefficient(PHI, E) * 3.0 * float(
        theory.a2(E)) / 16.0
    for seg in segments[::5]:
        mean, _ = quad(lambda t: math.sqrt(theory.temperature_ratio(t, PHI, E, RE)),
                       seg.t_start, seg.t_stop, epsabs=1e-14, epsrel=1e-12)
        mean /= seg.t_stop - seg.t_start
        # closed-form integral against adaptive quadrature: both at round-off level
        assert seg.rate == pytest.approx(coef.B + inertial * mean, rel=1e-10)
    # every segment spans at most the requested change of sqrt(y) (1%)
    for seg in segments[:-1]:
        ratio = math.sqrt(theory.temperature_ratio(seg.t_start, PHI, E, RE)
                          / theory.temperature_ratio(seg.t_stop, PHI, E, RE))
        assert ratio == pytest.approx(1.0 + settings.schedule_tolerance, rel=1e-9)


def test_corrected_openfoam_uniform_model_follows_gtsh_closed_form():
    """OpenFOAM's uniform Theta equation with the schedule: dy/dt* = -A_c0 y^1.5 - B'(t) y.

    Integrated to 1e-11 with an ODE solver, it must reproduce the GTSH closed form up to the
    piecewise-constant schedule error (K part, 1% steps in sqrt(y): measured 2e-5).
    """
    case = RunCase(PHI, E, RE, 8.0, 20.0)
    segments = tfm.thermal_drag_schedule(case, tfm.TfmSettings())
    a_c0 = tfm.openfoam_collision_coefficient(PHI, E)
    starts = np.array([s.t_start for s in segments])
    rates = np.array([s.rate for s in segments])

    def rhs(t, y):
        i = min(int(np.searchsorted(starts, t, side="right")) - 1, len(rates) - 1)
        return -a_c0 * y**1.5 - rates[i] * y

    sol = solve_ivp(rhs, (0.0, 20.0), [1.0], t_eval=[5.0, 10.0, 20.0], rtol=1e-11, atol=1e-13,
                    max_step=0.01)
    exact = theory.temperature_ratio(sol.t, PHI, E, RE)
    np.testing.assert_allclose(sol.y[0], exact, rtol=2e-4)


def test_sp_turns_openfoam_drag_rate_into_the_target():
    case = RunCase(PHI, E, RE, 8.0, 2.0)
    settings = tfm.TfmSettings()
    units = tfm.solver_units(case, settings)
    beta = tfm.beta_si(case, settings)
    # 3 beta/(1.5 phi rho_s) in t* units equals 36 (1-phi) F(phi,0)/(rho* Re_T0)
    assert 3 * beta / (1.5 * PHI * units.density) * units.time == pytest.approx(
        tfm.openfoam_drag_rate(PHI, RE, 1000.0), rel=1e-12)
    for seg in tfm.thermal_drag_schedule(case, settings):
        net = (3 * beta - seg.sp) / (1.5 * PHI * units.density) * units.time
        assert net == pytest.approx(seg.rate, rel=1e-12)


def test_field_text_round_trip_and_cell_order():
    rng = np.random.default_rng(4)
    n = 5
    scalar = rng.random((n, n, n))
    vector = rng.standard_normal((3, n, n, n))
    text_s = "internalField   " + tfm.format_scalar_field(scalar) + ";\nboundaryField\n{\n}\n"
    text_v = "internalField   " + tfm.format_vector_field(vector) + ";\nboundaryField\n{\n}\n"
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        ps, pv = Path(tmp) / "s", Path(tmp) / "v"
        ps.write_text(text_s)
        pv.write_text(text_v)
        flat_s = tfm.read_internal_field(ps)
        flat_v = tfm.read_internal_field(pv)
    # 12 significant digits are written
    np.testing.assert_allclose(tfm.to_grid(flat_s, n), scalar, rtol=1e-11)
    np.testing.assert_allclose(tfm.to_grid(flat_v, n), vector, rtol=1e-11, atol=1e-12)
    # OpenFOAM order: cell i + N j + N^2 k holds element [i, j, k]
    assert flat_s[1 + n * 2 + n * n * 3] == pytest.approx(scalar[1, 2, 3], rel=1e-11)


def test_filtered_initial_fields_keep_the_particle_kinetic_energy():
    from hcsflow.initial import random_state

    box = 6.0
    pos, vel = random_state(PHI, box, 7)
    fields = tfm.fields_from_particles(pos, vel, box, 6, 4.0)
    assert np.all(fields.theta >= 0.0)
    cell_volume = (box / 6) ** 3
    # sum_c alpha_c (3 Theta_c + |u_c|^2) V_c = V_p sum_i |v_i|^2 (weights sum to 1 per particle)
    lhs = np.sum(fields.alpha * (3 * fields.theta + np.sum(fields.velocity**2, axis=0)))
    rhs = np.pi / 6 * np.sum(vel**2) / cell_volume
    assert lhs == pytest.approx(rhs, rel=1e-10)
    # volume: sum alpha V_c = N pi/6
    assert np.sum(fields.alpha) * cell_volume == pytest.approx(len(pos) * np.pi / 6, rel=1e-12)


def test_decomposition_keeps_periodic_faces_inside_one_rank():
    n, ranks = 8, 3
    with pytest.raises(ValueError, match="n_procs"):
        tfm.cell_decomposition(5, 3)
    r = tfm.cell_decomposition(n, ranks).reshape((n, n, n), order="F")
    assert set(np.unique(r)) == {0, 1, 2}
    assert np.all(r[:, :, 0] == r[:, :, -1])
    for k in range(n):
        assert np.all(r[:, :, k] == r[0, 0, k])  # whole z layers


def test_bad_settings_name_the_argument():
    with pytest.raises(ValueError, match="cell_size"):
        tfm.n_cells_per_side(8.0, 3.0)
    with pytest.raises(ValueError, match="thermal_drag"):
        tfm.TfmSettings(thermal_drag="mfix")
    with pytest.raises(ValueError, match="phi"):
        RunCase(0.6, E, RE, 8.0, 1.0)
    with pytest.raises(ValueError, match="time_step"):
        tfm.TfmSettings(time_step=1.0, output_interval=0.5)


def test_cli_refuses_bad_arguments(tmp_path):
    base = [sys.executable, "-m", "hcsflow", "run", "tfm", "--restitution", "0.9", "--re-t0", "5",
            "--t-end", "1", "--out", str(tmp_path / "x.nc")]
    proc = subprocess.run(base + ["--phi", "0.7", "--box-length", "8"], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2 and "phi" in proc.stderr
    proc = subprocess.run(base + ["--phi", "0.2", "--box-length", "8", "--cell-size", "3"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "cell_size" in proc.stderr
    assert not (tmp_path / "x.nc").exists()


# --------------------------------------------------------------------------- real runs


@needs_openfoam
def test_uniform_run_follows_gtsh_hcst_and_the_uncorrected_does_not(tmp_path):
    from hcsflow.output import read_run

    case = RunCase(PHI, E, RE, 5.0, 5.0)
    settings = tfm.TfmSettings(n_modes=2)
    out = tfm.run_tfm(case, settings, tmp_path / "u.nc", initial="uniform", progress=None)
    ds = read_run(out)
    exact = theory.temperature_ratio(ds["t_star"].values, PHI, E, RE)
    # acceptance target: within 2% of the closed form (measured +0.12% at t* = 5, from the
    # first-order implicit time step dt* = 0.02)
    np.testing.assert_allclose(ds["T_ratio"].values, exact, rtol=0.02)
    assert ds["T_ratio"].sel(t_star=5.0) == pytest.approx(exact[-1], rel=0.02)
    assert np.all(ds["dphi_max"].values < 1e-9)  # uniform stays uniform
    assert not tfm.default_case_dir(out).exists()  # removed after success

    uncorrected = tfm.run_tfm(case, tfm.TfmSettings(n_modes=2, thermal_drag="openfoam"),
                              tmp_path / "o.nc", initial="uniform", progress=None)
    dev = read_run(uncorrected)["T_ratio"].sel(t_star=5.0) / exact[-1] - 1.0
    # OpenFOAM's own 3 beta Theta damps less than R_diss: +7% at t* = 5 (measured), i.e. the
    # correction is what brings the run onto the closed form
    assert dev > 0.03


@needs_openfoam
def test_particle_run_conserves_solids_and_meets_the_contract(tmp_path):
    from hcsflow.output import read_run

    case = RunCase(PHI, E, RE, 6.0, 1.0, seed=11)
    settings = tfm.TfmSettings(n_modes=2)
    out = tfm.run_tfm(case, settings, tmp_path / "p.nc", initial="particles",
                      case_dir=tmp_path / "case", progress=None)
    ds = read_run(out)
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
    settings = tfm.TfmSettings(n_modes=2, output_interval=0.25)
    full = tfm.run_tfm(case, settings, tmp_path / "full.nc", case_dir=tmp_path / "a",
                       progress=None)
    # interrupted copy: the last two output times lost, the one before half written
    shutil.copytree(tmp_path / "a", tmp_path / "b")
    times = tfm._time_dirs(tmp_path / "b")
    for _, p in times[-2:]:
        shutil.rmtree(p)
    half = times[-3][1] / "Theta.particles"
    half.write_bytes(half.read_bytes()[: len(half.read_bytes()) // 2])
    lines: list[str] = []
    resumed = tfm.run_tfm(case, settings, tmp_path / "resumed.nc", case_dir=tmp_path / "b",
                          progress=lines.append)
    assert any("resuming" in line and "removed incomplete" in line for line in lines)
    import xarray as xr

    a, b = xr.open_dataset(full), xr.open_dataset(resumed)
    # restart from 12-digit ASCII fields: agreement far below any physical change
    np.testing.assert_allclose(b["T_ratio"].values, a["T_ratio"].values, rtol=1e-7)
    np.testing.assert_allclose(b["dphi_max"].values, a["dphi_max"].values, rtol=1e-6)
    assert b.attrs["resumed"] == 1
    with pytest.raises(ValueError, match="other parameters"):
        tfm.run_tfm(RunCase(PHI, 0.8, RE, 6.0, 1.0, seed=5), settings, tmp_path / "c.nc",
                    case_dir=tmp_path / "b", progress=None)


@needs_openfoam
@needs_mpi
def test_two_ranks_match_serial(tmp_path):
    case = RunCase(PHI, E, RE, 6.0, 0.5, seed=11)
    settings = tfm.TfmSettings(n_modes=2, output_interval=0.25)
    import xarray as xr

    serial = xr.open_dataset(tfm.run_tfm(case, settings, tmp_path / "s.nc", progress=None))
    par = xr.open_dataset(tfm.run_tfm(case, settings, tmp_path / "p.nc", n_procs=2,
                                      progress=None))
    # domain decomposition changes only the order of sums (measured 1e-11)
    np.testing.assert_allclose(par["T_ratio"].values, serial["T_ratio"].values, rtol=1e-8)
    np.testing.assert_allclose(par["dphi_max"].values, serial["dphi_max"].values, rtol=1e-7)
    assert np.max(np.abs(par["solids_volume_error"].values)) < 1e-6
    assert par.attrs["n_procs"] == 2


@needs_openfoam
def test_divergence_is_reported_and_the_log_kept(tmp_path):
    case = RunCase(PHI, E, RE, 6.0, 0.5, seed=3)
    settings = tfm.TfmSettings(n_modes=2)
    fields = tfm.load_initial_fields("particles", case, settings)
    fields.theta[2, 2, 2] = -1.0  # sqrt(Theta) of a negative Theta: NaN, trapped (SIGFPE)
    root = tmp_path / "case"
    tfm.write_case(root, case, settings, fields)
    tfm._run_utility(["blockMesh"], root, "log.blockMesh")
    with pytest.raises(tfm.TfmError, match="SIGFPE"):
        tfm.run_solver(root, 1, tfm.solver_units(case, settings).time, case.t_end,
                       progress=None)
    assert (root / f"log.{tfm.SOLVER}").stat().st_size > 0
    snap = tfm.Snapshot(0.0, fields.alpha, fields.velocity, fields.theta)
    assert "negative" in tfm.check_snapshot(snap, settings.alpha_max)


# --------------------------------------------------------------------------- slow studies


@pytest.mark.slow
@needs_openfoam
def test_uniform_hcst_to_t20_within_two_percent(tmp_path):
    from hcsflow.output import read_run

    case = RunCase(PHI, E, RE, 8.0, 20.0)
    ds = read_run(tfm.run_tfm(case, tfm.TfmSettings(), tmp_path / "u.nc", initial="uniform",
                              progress=None))
    for t in (5.0, 10.0, 20.0):
        exact = theory.temperature_ratio(t, PHI, E, RE)
        # acceptance target 2% (measured +0.12%, +0.14%, +0.15%)
        assert ds["T_ratio"].sel(t_star=t) == pytest.approx(exact, rel=0.02)


@pytest.mark.slow
@needs_openfoam
def test_clustering_case_on_two_grids(tmp_path, repo):
    """The clustering figure: dphi_max(t*) on grids d and d/2 (``scripts/bench_tfm.py`` has the
    benchmark; this writes ``results/figures/tfm_dphi_max_grids.png``)."""
    from hcsflow.output import read_run

    runs = tfm.clustering_study(tmp_path, repo / "results" / "figures" / "tfm_dphi_max_grids.png")
    for ds in runs:
        assert np.max(np.abs(ds["solids_volume_error"].values)) < 1e-6
        # the case clusters: dphi_max grows past its initial value and is rising at the end
        assert ds["dphi_max"].values[-1] > ds["dphi_max"].values[0]
        assert ds["dphi_max"].values[-1] > ds["dphi_max"].values[-5]
    assert read_run is not None
