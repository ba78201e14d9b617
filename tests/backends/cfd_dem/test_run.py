"""CFD-DEM runs: real LIGGGHTS runs at tiny sizes, against theory and conservation laws; resume,
solver errors, two MPI ranks, the command line's refusals and the snapshots.

The gas-solid HCS runs replicates of the paper's case (L* 8, t* 20): four in the default suite;
the 24 with the thermal drag are marked slow, and two of a larger box to t* 10 with the thermal
drag, against the GTSH HCSt, are in the default suite.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

from hcsflow.kinetic import hcst
from hcsflow.output import read_run
from tests.markers import needs_liggghts, needs_mpi

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def _run(tmp_path, name, *extra, check=True):
    out = tmp_path / f"{name}.nc"
    cmd = [sys.executable, "-m", "hcsflow", "run", "cfd-dem", "--out", str(out), *map(str, extra)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    if check:
        assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    return out, proc


@needs_liggghts
def test_granular_hcs_follows_haff(tmp_path):
    """Granular HCS (no gas): T(t) within 10% of Haff's law to t* = 20 (L* = 12, 660 spheres).

    The DEM runs 3-7% above Haff's law; docs/cfd_dem.md says where that comes from.
    """
    out, _ = _run(tmp_path, "granular", "--phi", 0.2, "--restitution", 0.9, "--box-length", 12,
                  "--t-end", 20, "--seed", 1, "--granular")
    ds = read_run(out)
    haff = hcst.haff_temperature_ratio(ds.t_star.values, 0.2, 0.9)
    ratio = ds.T_ratio.values / haff
    assert np.all(np.abs(ratio - 1.0) < 0.10), ratio
    assert ds.attrs["granular"] == 1
    from hcsflow.snapshot import read_state

    state = read_state(out.with_name("granular.final.nc"))  # the last particle state
    assert state.attrs["kind"] == "particles" and state.attrs["t_star"] == ds.t_star.values[-1]
    assert state.sizes["particle"] == ds.attrs["n_particles"]
    # T of the saved velocities is the run's last T/T0 (T0 = 1 up to the drift removal)
    v = state["velocity"].values
    assert np.mean((v - v.mean(0)) ** 2) == pytest.approx(ds.T_ratio.values[-1], rel=1e-6)


def _gas_solid_replicates(tmp, replicates, *extra_all):
    """phi 0.2, e 0.9, Re_T0 5, L* 8 (196 spheres), t* 20: replicates 0..n-1, two at a time.

    Replicate 0 logs the momentum error of every coupling step and removes no drift.
    """
    base = ["--phi", 0.2, "--restitution", 0.9, "--re-t0", 5, "--box-length", 8, "--t-end", 20,
            "--seed", 11, *extra_all]
    procs, outs = [], []
    for k in range(replicates):
        out = tmp / f"rep{k}.nc"
        extra = ["--momentum-log", "--drift-interval", 1000] if k == 0 else []
        cmd = [sys.executable, "-m", "hcsflow", "run", "cfd-dem", "--out", str(out),
               *map(str, base), "--replicate", str(k), *map(str, extra)]
        procs.append(subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                      text=True))
        outs.append(out)
        if len(procs) % 2 == 0 or k == replicates - 1:
            for p in procs[-2:]:
                log = p.communicate(timeout=900)[0]
                assert p.returncode == 0, log[-3000:]
    return [read_run(o) for o in outs]


@pytest.fixture(scope="module")
def gas_solid_runs(tmp_path_factory):
    """The paper's CFD-DEM (mean drag only): four replicates."""
    return _gas_solid_replicates(tmp_path_factory.mktemp("gs"), 4)


@pytest.fixture(scope="module")
def thermal_drag_runs(tmp_path_factory):
    """With the thermal drag of Wylie et al. (``--thermal-drag wylie``): 24 replicates."""
    return _gas_solid_replicates(tmp_path_factory.mktemp("gs_td"), 24, "--thermal-drag", "wylie",
                                 "--kernel", "trilinear")


@pytest.fixture(scope="module")
def gas_solid_run(gas_solid_runs):
    return gas_solid_runs[0]


def _mean_drag_hcst(t, phi, e, re_t0, rho_star=1000.0):
    """HCSt with the CFD-DEM's own closure: thermal drag = mean drag (1-phi) F(phi, 0), no K."""
    a = hcst.haff_coefficient(phi, e)
    b = 36.0 * (1.0 - phi) * hcst.beetstra_drag(phi, 0.0) / (rho_star * re_t0)
    return (1.0 + (1.0 + a / b) * np.expm1(0.5 * b * t)) ** -2


def _replicate_mean(runs):
    t = runs[0].t_star.values
    for r in runs:
        np.testing.assert_array_equal(r.t_star.values, t)
    return t, np.mean([r.T_ratio.values for r in runs], axis=0)


@needs_liggghts
def test_gas_solid_hcs_follows_its_own_drag_closure(gas_solid_runs):
    """Replicate-mean T(t) within 10% of the HCSt with the mean-drag closure, to t* = 20.

    One replicate of 196 spheres scatters by +-5%; the mean of four by about half that.
    """
    t, temp = _replicate_mean(gas_solid_runs)
    ratio = temp / _mean_drag_hcst(t, 0.2, 0.9, 5.0)
    assert np.all(np.abs(ratio - 1.0) < 0.10), ratio


@needs_liggghts
def test_short_gas_solid_hcs_with_thermal_drag_follows_gtsh(tmp_path):
    """In the default suite: the CFD-DEM with the thermal drag against the GTSH HCSt closed form
    (the kinetic theory's cooling, not the CFD-DEM's own closure), two replicates of a larger
    box (phi 0.2, e 0.9, Re_T0 5, L* 16, 1564 spheres) to t* 10, within the slow test's 10%.
    Measured: the mean +8.1% at most (at t* 10; the replicates +8.8% and +7.5%), of which the
    soft contacts' excess over Haff's law is most (docs/cfd_dem.md); P1/P2 stays below 0.48, so
    no vortex has formed."""
    outs = []
    procs = []
    for k in range(2):
        out = tmp_path / f"td{k}.nc"
        procs.append(subprocess.Popen(
            [sys.executable, "-m", "hcsflow", "run", "cfd-dem", "--phi", "0.2", "--restitution",
             "0.9", "--re-t0", "5", "--box-length", "16", "--t-end", "10", "--seed", "11",
             "--replicate", str(k), "--thermal-drag", "wylie", "--kernel", "trilinear",
             "--out", str(out)],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True))
        outs.append(out)
    for proc in procs:
        log = proc.communicate(timeout=900)[0]
        assert proc.returncode == 0, log[-3000:]
    t, temp = _replicate_mean([read_run(o) for o in outs])
    ratio = temp / hcst.temperature_ratio(t, 0.2, 0.9, 5.0)
    assert np.all(np.abs(ratio - 1.0) < 0.10), ratio


@pytest.mark.slow
@needs_liggghts
def test_gas_solid_hcs_with_thermal_drag_within_10_percent_of_gtsh(thermal_drag_runs):
    """With the thermal drag, the replicate mean follows the GTSH HCSt closed form within 10%.

    Measured: at most +7% (t* = 20), one standard error of the mean of 24 0.8 points (round-off
    alone, e.g. another order of a sum, moves the mean of 16 by 0.7 points); the same replicates
    without gas run +6% above Haff's law (the soft contacts, docs/cfd_dem.md): the gas's share
    of the excess is 0.7 +- 1.2 points.
    """
    t, temp = _replicate_mean(thermal_drag_runs)
    ref = hcst.temperature_ratio(t, 0.2, 0.9, 5.0)
    ratio = temp / ref
    assert np.all(np.abs(ratio - 1.0) < 0.10), ratio
    assert thermal_drag_runs[0].attrs["settings.thermal_drag"] == "wylie"


@needs_liggghts
@pytest.mark.parametrize("runs", ["gas_solid_runs",
                                  pytest.param("thermal_drag_runs", marks=pytest.mark.slow)])
def test_gas_solid_momentum_conserved_per_coupling_step(runs, request):
    """Particle + gas momentum change per coupling step / sum m|v| < 1e-10, no drift removal."""
    run = request.getfixturevalue(runs)[0]
    err = run["momentum_error_per_step"].values
    assert err.size > 900
    assert err.max() < 1e-10
    assert run.attrs["drift_removals"] == 0
    assert run.attrs["pressure_force"] == "on"
    # the run file's per-output record: particles + gas momentum, relative to N m sqrt(T0)
    assert run["momentum_error"].dims == ("t_star",)
    assert float(run["momentum_error"].max()) < 1e-10


@needs_liggghts
def test_gaussian_kernel_on_fine_cells_conserves_momentum_and_records_itself(tmp_path):
    """A real coupled run with the Gaussian kernel (FWHM 3 d) on cells of 1 d, finer than the
    trilinear kernel allows at this phi: particles plus gas conserve momentum per coupling step
    to round-off, and the run file names the kernel."""
    out, _ = _run(tmp_path, "gauss", "--phi", 0.2, "--restitution", 0.9, "--re-t0", 5,
                  "--box-length", 8, "--t-end", 1, "--seed", 11, "--kernel", "gaussian",
                  "--kernel-width", 3, "--cell-size", 1, "--momentum-log", "--drift-interval",
                  1000)
    run = read_run(out)
    assert run.attrs["settings.kernel"] == "gaussian" and run.attrs["gas_cells"] == 8
    assert "Gaussian of FWHM 3 d" in run.attrs["gas_model"]
    assert run["momentum_error_per_step"].values.max() < 1e-10
    assert run.T_ratio.values[-1] < 1.0


@needs_liggghts
def test_run_file_records_parameters(gas_solid_run):
    from hcsflow.dem import dem_parameters

    a = gas_solid_run.attrs
    assert a["method"] == "cfd_dem" and a["phi"] == 0.2 and a["re_t0"] == 5.0
    assert a["settings.dem_substeps"] == 20 and a["dem.dt_dem"] == pytest.approx(
        dem_parameters(0.2, 0.9).dt_dem)
    assert "version_numpy" in a


@needs_liggghts
def test_resume_after_interruption_matches_uninterrupted(tmp_path):
    """Stop after 96 coupling steps (checkpoint), start again: same result as one whole run."""
    args = ["--phi", 0.2, "--restitution", 0.9, "--re-t0", 5, "--box-length", 6, "--t-end", 4,
            "--seed", 5]
    whole, _ = _run(tmp_path, "whole", *args)
    part = tmp_path / "part.nc"
    proc = subprocess.run([sys.executable, "-m", "hcsflow", "run", "cfd-dem", "--out", str(part),
                           *map(str, args), "--max-steps", "96"], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0 and not part.exists()
    assert (tmp_path / "part.nc.work" / "checkpoint.npz").exists()
    _, proc = _run(tmp_path, "part", *args)
    assert "resumed from checkpoint" in proc.stdout
    a, b = read_run(whole), read_run(part)
    np.testing.assert_array_equal(a.t_star.values, b.t_star.values)
    # one rank, atoms in ID order, no contact history, the gas state stored: bit for bit
    np.testing.assert_array_equal(b.T_ratio.values, a.T_ratio.values)
    for name in a.data_vars:
        np.testing.assert_array_equal(b[name].values, a[name].values, err_msg=name)
    assert not (tmp_path / "part.nc.work").exists()


@needs_liggghts
def test_liggghts_error_fails_the_run_with_its_message(tmp_path):
    """A LIGGGHTS error (neighbour-list overflow from an absurd skin, which the command line and
    the config refuse, so it is set through the API) raises SolverFailed with LIGGGHTS' ERROR
    line, keeps the work directory and its logs, and writes no output."""
    from hcsflow.backends.base import SolverFailed
    from hcsflow.backends.cfd_dem.solver import CFDDEMCase, CFDDEMSettings, RunSpec
    from hcsflow.backends.cfd_dem.supervisor import supervise

    out = tmp_path / "fail.nc"
    work = tmp_path / "fail.nc.work"
    case = CFDDEMCase(phi=0.2, restitution=0.9, re_t0=5.0, box_length=6.0, t_end=1.0)
    settings = CFDDEMSettings()
    object.__setattr__(settings, "skin", 20.0)  # past the schema's range, on purpose
    spec = RunSpec(case=case, settings=settings, out=str(out), work_dir=str(work))
    with (open(tmp_path / "progress.txt", "w") as progress,
          pytest.raises(SolverFailed, match="Neighbor list overflow")):
        supervise(spec, stream=progress)
    tail = (work / "liggghts.screen.tail").read_text()
    assert "ERROR" in tail and "Neighbor list overflow" in tail
    assert not out.exists()
    assert (work / "spec.json").exists()
    _, proc = _run(tmp_path, "refused", "--phi", 0.2, "--restitution", 0.9, "--box-length", 6,
                   "--t-end", 1, "--skin", 20, check=False)
    assert proc.returncode == 2 and "--skin = 20.0 is not allowed" in proc.stderr


@needs_liggghts
def test_runaway_energy_stops_the_run(tmp_path, tiny_state):
    """Two overlapping spheres in the initial state blow up: the run stops with a clear error."""
    from hcsflow.initial import write_initial_state

    pos = tiny_state["position"].values.copy()
    pos[0] = pos[1] + [0.05, 0.0, 0.0]
    tiny_state["position"].values[...] = pos
    bad = tmp_path / "overlap.nc"
    write_initial_state(tiny_state, bad)
    out, proc = _run(tmp_path, "runaway", "--phi", 0.2, "--restitution", 0.9, "--box-length", 6,
                     "--t-end", 1, "--initial", bad, check=False)
    assert proc.returncode == 1
    assert "cannot heat up" in proc.stderr
    assert not out.exists()


@needs_liggghts
@needs_mpi
@pytest.mark.parametrize("thermal_drag", ["none", "wylie"])
def test_two_mpi_ranks_match_serial_and_conserve_momentum(tmp_path, thermal_drag):
    """mpirun -np 2: LIGGGHTS splits the box, the gas fields are summed over ranks."""
    args = ["--phi", 0.2, "--restitution", 0.9, "--re-t0", 5, "--box-length", 10, "--t-end", 2,
            "--seed", 3, "--momentum-log", "--thermal-drag", thermal_drag]
    if thermal_drag == "wylie":  # the thermal drag works with the trilinear kernel only
        args += ["--kernel", "trilinear"]
    serial, _ = _run(tmp_path, "serial", *args)
    parallel, _ = _run(tmp_path, "parallel", *args, "--np", 2)
    a, b = read_run(serial), read_run(parallel)
    assert a.attrs["n_procs"] == 1 and b.attrs["n_procs"] == 2
    # same physics; force sums in another order: round-off, amplified by collisions
    np.testing.assert_allclose(b.T_ratio.values, a.T_ratio.values, rtol=1e-8)
    assert float(b["momentum_error_per_step"].max()) < 1e-10
    assert float(b["momentum_error"].max()) < 1e-10


@needs_liggghts
def test_the_initial_state_of_another_case_is_refused(tmp_path, tiny_initial_state):
    """The shared state of (phi 0.2, L* 6, replicate 2) is refused by a run of another box or
    replicate, naming the mismatch, before LIGGGHTS starts; its own case runs from it."""
    base = ["--phi", 0.2, "--restitution", 0.9, "--t-end", 0.2, "--seed", 11,
            "--initial", tiny_initial_state]
    for other, word in ((["--box-length", 7, "--replicate", 2], "box_length"),
                        (["--box-length", 6, "--replicate", 0], "replicate")):
        _, proc = _run(tmp_path, "other", *base, *other, check=False)
        assert proc.returncode == 2, proc.stderr
        assert f"has {word} = " in proc.stderr and "but the run asks for" in proc.stderr
    out, _ = _run(tmp_path, "own", *base, "--box-length", 6, "--replicate", 2)
    assert read_run(out).attrs["initial_state"] == str(tiny_initial_state)


def test_bad_arguments_are_refused(tmp_path):
    _, proc = _run(tmp_path, "bad", "--phi", 0.7, "--restitution", 0.9, "--box-length", 6,
                   "--t-end", 1, check=False)
    assert proc.returncode == 2 and "--phi = 0.7" in proc.stderr
    _, proc = _run(tmp_path, "bad", "--phi", 0.2, "--restitution", 0.9, "--box-length", 6,
                   "--t-end", 1, "--thermal-drag", "koch", check=False)
    assert proc.returncode == 2 and "--thermal-drag = 'koch' is not allowed" in proc.stderr
    _, proc = _run(tmp_path, "bad", "--phi", 0.2, "--restitution", 0.9, "--box-length", 6,
                   "--t-end", 1, "--rho-star", 10, "--re-t0", 0.1, check=False)
    assert proc.returncode == 2 and "drag relaxation time, above 0.2" in proc.stderr


@needs_liggghts
def test_snapshots_and_vtk(tmp_path):
    out, _ = _run(tmp_path, "snap", "--phi", 0.2, "--restitution", 0.9, "--box-length", 6,
                  "--t-end", 2, "--snapshot-interval", 1.0, "--vtk-dir", tmp_path / "vtk")
    snaps = xr.open_dataset(tmp_path / "snap_snapshots.nc")
    assert snaps.sizes["snapshot"] == 3 and snaps["position"].shape[2] == 3
    assert len(list((tmp_path / "vtk").glob("*.vtp"))) == 3
