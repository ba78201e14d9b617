"""DNS runs (``hcs``, ``cli``): a real HCS run at a tiny size with resume, the command line and
its benchmark, and the paper's HCS case (slow)."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest


def test_run_tiny_with_resume(tmp_path):
    # A real DNS run at a tiny size (N = 10 spheres, 18^3 nodes); interrupted after its second
    # output and resumed from the checkpoint, it must equal the uninterrupted run bit for bit.
    from hcsflow.backends.dns.hcs import run_hcs
    from hcsflow.output import validate_run

    kwargs = dict(phi=0.2, restitution=0.9, re_t0=5.0, box_length=3.0, t_end=1.5, seed=11,
                  resolution=6, output_interval=0.5)
    lines: list[str] = []
    full = run_hcs(**kwargs, log=lines.append)
    assert validate_run(full) == []
    t = full["T_ratio"].values
    assert t[0] == pytest.approx(1.0, rel=1e-12)
    assert np.all(np.diff(t) < 0)  # cooling
    assert float(full["momentum_error"].max()) < 1e-3
    assert any("t* = 1.500" in line for line in lines)

    ckpt = tmp_path / "run.nc.ckpt.npz"

    class Stop(Exception):
        pass

    def stop_on_second(line: str) -> None:
        if line.startswith("t* = 1.000"):
            raise Stop

    with pytest.raises(Stop):
        run_hcs(**kwargs, checkpoint=ckpt, checkpoint_every=0.0, log=stop_on_second)
    assert ckpt.exists()
    resumed_lines: list[str] = []
    again = run_hcs(**kwargs, checkpoint=ckpt, checkpoint_every=0.0, log=resumed_lines.append)
    assert resumed_lines[0].startswith("resumed")
    np.testing.assert_array_equal(again["T_ratio"].values, full["T_ratio"].values)
    np.testing.assert_array_equal(again["R"].values, full["R"].values)


def test_cli_run_and_bench(tmp_path, python, repo):
    out = tmp_path / "run.nc"
    proc = subprocess.run(
        [python, "-m", "hcsflow", "run", "dns", "--phi", "0.2", "--restitution", "0.9",
         "--re-t0", "5", "--box-length", "3", "--t-end", "0.5", "--seed", "11",
         "--resolution", "6", "--output-interval", "0.25", "--out", str(out)],
        cwd=repo, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    from hcsflow.output import read_run

    ds = read_run(out)
    assert ds.attrs["method"] == "dns"
    assert not out.with_name("run.nc.ckpt.npz").exists()
    from hcsflow.snapshot import read_state

    state = read_state(tmp_path / "run.final.nc")  # the last particle state, for the pictures
    assert state.attrs["kind"] == "particles" and state.attrs["t_star"] == ds.t_star.values[-1]
    assert state.sizes["particle"] == ds.attrs["n_particles"]
    assert state["position"].min() >= 0.0 and state["position"].max() < 3.0
    bad = subprocess.run(
        [python, "-m", "hcsflow", "run", "dns", "--phi", "0.2", "--restitution", "0.9",
         "--re-t0", "5", "--box-length", "3.3", "--t-end", "0.5", "--seed", "11",
         "--resolution", "6", "--out", str(tmp_path / "bad.nc")],
        cwd=repo, capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "box_length" in bad.stderr
    bench = subprocess.run([python, "-m", "hcsflow", "bench", "lbm", "--size", "16",
                            "--steps", "2", "--json"], cwd=repo, capture_output=True,
                           text=True, timeout=300)
    assert bench.returncode == 0, bench.stderr
    record = json.loads(bench.stdout)
    assert record["mlups"] > 0 and record["size"] == 16
    coupled = subprocess.run([python, "-m", "hcsflow", "bench", "dns-coupled", "--phi", "0.3",
                              "--box-length", "2", "--resolution", "6", "--steps", "2",
                              "--repeats", "1", "--json"], cwd=repo, capture_output=True,
                             text=True, timeout=300)
    assert coupled.returncode == 0, coupled.stderr
    record = json.loads(coupled.stdout)
    assert {"fluid_mlups", "coupled_mlups", "ratio", "phi", "box_length", "resolution",
            "threads"} <= set(record)
    assert record["n_particles"] > 0 and record["nodes"] == 12**3
    assert record["ratio"] == record["coupled_mlups"] / record["fluid_mlups"] > 0


@pytest.mark.parametrize("boundary", ["bounce_back", "psm"])
def test_short_hcs_follows_hcst(boundary):
    """In the default suite: the DNS cooling against the HCSt closed form (Haff's collisional
    cooling with a2 and the Wylie, Koch & Ladd thermal drag, a theory the DNS does not use):
    phi 0.2, e 0.9, Re_T0 5, L* 6 (83 spheres, 8 nodes per d) to t* 5, replicates 0 and 1 of
    seed 11. Measured with bounce-back: the replicates within -4.3% and +5.3% of it, their mean
    within 2.4% (T falls to 0.35 by t* 5); with the partially saturated method, its radius
    calibrated at the run's tau (2026-12-25): -3.9% and +5.1%, the mean within 1.7% (with the
    input radius d/2 uncalibrated it was 4.0%); tolerance 7% on the mean."""
    from hcsflow.backends.dns.hcs import run_hcs
    from hcsflow.kinetic import hcst

    runs = [run_hcs(phi=0.2, restitution=0.9, re_t0=5.0, box_length=6.0, t_end=5.0, seed=11,
                    replicate=k, resolution=8, log=lambda line: None, boundary=boundary)
            for k in range(2)]
    assert runs[0].attrs["boundary"] == boundary
    t = runs[0]["t_star"].values
    mean = np.mean([ds["T_ratio"].values for ds in runs], axis=0)
    reference = hcst.temperature_ratio(t, 0.2, 0.9, 5.0, 1000.0)
    assert reference[-1] < 0.5
    assert np.abs(mean / reference - 1).max() < 0.07


@pytest.mark.slow
@pytest.mark.parametrize("boundary", ["bounce_back", "psm"])
def test_hcs_follows_hcst(tmp_path, boundary):
    """The paper's gas-solid HCS case: replicate-mean T(t) within 15% of the HCSt closed form.

    196 spheres scatter by +-5% per replicate (replicates 0, 1, 2 of seed 11, drift removed
    every t*, peaked at +14.4%, +15.8%, +6.5% at 9f67e00; the mean at +10.5%), so the target
    is applied to the mean of three, as for CFD-DEM. About 5 minutes on 2 cores. With the
    partially saturated method, its radius calibrated at the run's tau (2026-12-25): +8.9%,
    +4.8%, +7.1%, the mean within 4.9% (uncalibrated, d/2: the mean -8.6%).
    """
    from hcsflow.backends.dns.hcs import run_hcs
    from hcsflow.kinetic import hcst

    runs = [run_hcs(phi=0.2, restitution=0.9, re_t0=5.0, box_length=8.0, t_end=20.0, seed=11,
                    replicate=k, resolution=8, boundary=boundary) for k in range(3)]
    t = runs[0]["t_star"].values
    for ds in runs:
        np.testing.assert_array_equal(ds["t_star"].values, t)
    mean = np.mean([ds["T_ratio"].values for ds in runs], axis=0)
    t_hcst = hcst.temperature_ratio(t, 0.2, 0.9, 5.0, 1000.0)
    for k, ds in enumerate(runs):  # printed with -s, for the docs
        dev = ds["T_ratio"].values / t_hcst - 1
        print(f"replicate {k}: largest T/T_HCSt - 1 = {dev[np.abs(dev).argmax()]:+.4f} at t* = "
              f"{t[np.abs(dev).argmax()]:g}, at t* = 20: {dev[-1]:+.4f}; drift removed "
              f"{ds.attrs['drift_removed_fluid_max']:.2e} (fluid), momentum error "
              f"{float(ds['momentum_error'].max()):.2e}")
    print(f"mean of 3: largest deviation {np.abs(mean / t_hcst - 1).max():.4f}")
    assert np.abs(mean / t_hcst - 1).max() < 0.15
