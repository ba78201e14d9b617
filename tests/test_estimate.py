"""The cost estimate of a config, before anything runs."""

from __future__ import annotations

import json
import subprocess

import pytest

from hcsflow.config import prepare_config
from hcsflow.estimate import SMALL_JOB_SECONDS, estimate_config


def _config(**study):
    base = {"name": "s", "method": "cfd_dem", "phi": [0.2], "restitution": [0.9],
            "re_t0": [5], "box_length": [8, 12], "replicates": 2, "t_end": 20}
    base.update(study)
    return prepare_config({"studies": [base]})


def test_jobs_are_the_runs_states_and_tables():
    est = estimate_config(_config())
    study = est["studies"][0]
    assert study["jobs"] == 2 * 2 + 1  # runs, and the study's criteria
    # (L*, replicate) states; Table 1, the HCSt figure, Figs. 1-3, the linear-stability
    # figure and the methods table; one diagnostics figure per condition (one here) and one 3D
    # picture per method
    assert est["shared"]["jobs"] == 4 + 7 + 1 + 1
    assert est["total"]["jobs"] == 18 and est["gpu_hours"] == 0.0
    assert est["core_hours"] == est["total"]["core_hours"] > 0.0


@pytest.mark.parametrize("method", ["cfd_dem", "dns", "tfm"])
def test_core_time_grows_with_the_work(method):
    """Twice the replicates: twice the run cost; a longer run: more, by the run term."""
    sizes = {"cfd_dem": [8], "dns": [4], "tfm": [8]}[method]
    one = estimate_config(_config(method=method, box_length=sizes, replicates=1, t_end=4))
    two = estimate_config(_config(method=method, box_length=sizes, replicates=2, t_end=4))
    longer = estimate_config(_config(method=method, box_length=sizes, replicates=1, t_end=8))
    run = one["studies"][0]["core_hours"] - SMALL_JOB_SECONDS / 3600
    assert two["studies"][0]["core_hours"] - SMALL_JOB_SECONDS / 3600 == pytest.approx(2 * run)
    assert longer["studies"][0]["core_hours"] > one["studies"][0]["core_hours"]
    assert one["methods"][method]["peak_mem_mb"] > 0


def test_dns_on_a_gpu_counts_gpu_hours():
    cfg = _config(method="dns", box_length=[4], settings={"device": "cuda"})
    est = estimate_config(cfg)
    assert est["gpu_hours"] > 0.0 and est["methods"]["dns"]["gpu_hours"] == est["gpu_hours"]


@pytest.mark.parametrize("device, other", [("cpu", "cuda"), ("cuda", "cpu")])
def test_dns_is_also_costed_on_the_other_device(device, other):
    """A DNS study shows what it would cost on the device it is not configured for: the same
    numbers as configuring that device."""
    est = estimate_config(_config(method="dns", box_length=[4, 6], settings={"device": device}))
    swapped = estimate_config(_config(method="dns", box_length=[4, 6],
                                      settings={"device": other}))
    (alt,) = est["alternatives"]
    assert alt["device"] == other and alt["jobs"] == 2 * 2
    run_hours = swapped["studies"][0]["core_hours"] - SMALL_JOB_SECONDS / 3600
    assert alt["core_hours"] == pytest.approx(run_hours)
    assert alt["gpu_hours"] == pytest.approx(swapped["studies"][0]["gpu_hours"])
    assert (alt["gpu_hours"] > 0) == (other == "cuda")
    assert estimate_config(_config())["alternatives"] == []  # CFD-DEM has no device choice


def test_command_line_prints_and_gives_json(repo, python, tmp_path):
    proc = subprocess.run([python, "-m", "hcsflow", "estimate", "config.yaml", "--json"],
                          cwd=repo, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    est = json.loads(proc.stdout)
    assert est["core_hours"] > 0 and set(est["methods"]) == {"cfd_dem", "dns", "tfm"}
    text = subprocess.run([python, "-m", "hcsflow", "estimate", "config/paper.yaml"],
                          cwd=repo, capture_output=True, text=True, timeout=120)
    assert text.returncode == 0, text.stderr
    assert "total" in text.stdout and "GPU" in text.stdout
    assert "fig1_dns_phi01 on cpu instead" in text.stdout


@pytest.mark.parametrize("box_length, n_spheres, seconds_per_step, rel",
                         [(20, 3056, 0.187, 0.1), (8, 196, 0.0065, 1.5)])
def test_cpu_dns_estimate_follows_the_measured_coupled_steps(box_length, n_spheres,
                                                             seconds_per_step, rel):
    # BENCHMARKS.md, DNS coupled step (`hcsflow bench dns-coupled --phi 0.2 --resolution 8`,
    # float64, two threads, 2026-12-18): 0.187 s at 160^3 (3056 spheres, populations in main
    # memory, as in the paper's boxes): within 10%; 6.5 ms at 64^3 (196 spheres, in the L3
    # cache, where the fluid and the particle side are faster per node and sphere): not below
    # it, and within a factor 2.5.
    from hcsflow.backends.dns.backend import _START_SECONDS, BACKEND
    from hcsflow.backends.dns.settings import DNSSettings
    from hcsflow.case import RunCase
    from hcsflow.placement import n_particles

    settings = DNSSettings(resolution=8, device="cpu")
    case = RunCase(phi=0.2, restitution=0.9, re_t0=5.0, box_length=box_length, t_end=1.0)
    assert n_particles(0.2, box_length) == n_spheres
    steps = case.t_end * settings.resolution / settings.velocity_scale
    per_step = (BACKEND.estimate(case, settings).seconds - _START_SECONDS) / steps
    assert seconds_per_step <= per_step * (1 + 0.1) and per_step <= seconds_per_step * (1 + rel)


@pytest.mark.parametrize("box_length, n_spheres, measured", [(8, 293, (0.0110, 0.0154)),
                                                             (12, 990, (0.0369, 0.0398))])
def test_psm_dns_estimate_follows_the_measured_steps(box_length, n_spheres, measured):
    # BENCHMARKS.md, the partially saturated method against bounce-back (`hcsflow bench
    # dns-coupled --phi 0.3 --resolution 10 --boundary psm`, float64, two threads, 2026-12-25):
    # 11.0-15.4 ms per step at L* 8, 36.9-39.8 ms at L* 12; the estimate not below the fastest
    # by more than 10% and within 1.5 times the slowest (it is bounce-back's, halved).
    from hcsflow.backends.dns.backend import _START_SECONDS, BACKEND
    from hcsflow.backends.dns.settings import DNSSettings
    from hcsflow.case import RunCase
    from hcsflow.placement import n_particles

    case = RunCase(phi=0.3, restitution=0.9, re_t0=5.0, box_length=box_length, t_end=1.0)
    assert n_particles(0.3, box_length) == n_spheres
    per_step = {}
    for boundary in ("bounce_back", "psm"):
        settings = DNSSettings(resolution=10, device="cpu", boundary=boundary)
        steps = case.t_end * settings.resolution / settings.velocity_scale
        per_step[boundary] = (BACKEND.estimate(case, settings).seconds - _START_SECONDS) / steps
    assert measured[0] <= per_step["psm"] * 1.1 and per_step["psm"] <= measured[1] * 1.5
    assert per_step["psm"] < per_step["bounce_back"]


def _benchmark(path, seconds: float, cpu: float) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("s\th:m:s\tmax_rss\tcpu_time\n"
                    f"{seconds}\t0:00:00\t1.0\t{cpu}\n")


def test_compare_pairs_only_the_runs_measured_and_leaves_resumed_ones_out(tmp_path):
    """``--compare`` divides the estimate of the runs that have a benchmark file by their own
    measured CPU (a half-done study reads the ratio of what ran, not of the whole config), and
    leaves out a run whose log says it resumed (its file times the last attempt only)."""
    from hcsflow.config import iter_cases
    from hcsflow.estimate import _case_estimates, _study_settings, measured_runs

    cfg = _config()
    study = cfg["studies"][0]
    cases = list(iter_cases(study))
    bench = tmp_path / "benchmarks"
    root = bench / "runs" / "cfd_dem" / "s"
    _benchmark(root / cases[0].label / "rep0.tsv", 30.0, 10.0)
    _benchmark(root / cases[0].label / "rep1.tsv", 60.0, 30.0)  # resumed: left out
    log = tmp_path / "logs" / "runs" / "cfd_dem" / "s" / cases[0].label / "rep1.log"
    log.parent.mkdir(parents=True)
    log.write_text("resumed from checkpoint at t* = 10\n")
    backend, settings = _study_settings(cfg, study)
    est = next(_case_estimates(backend, study, settings))[1].core_seconds  # cases[0]'s
    m = measured_runs(cfg, str(bench))
    assert (m["runs"], m["runs_configured"], m["resumed"]) == (1, 4, 1)
    assert m["cpu_seconds"] == 10.0 and m["wall_seconds"] == 30.0
    assert m["estimate_over_measured_wall"] == pytest.approx(est / 30.0, rel=1e-12)
    assert m["estimate_over_measured_cpu"] == pytest.approx(est / 10.0, rel=1e-12)
    assert m["methods"]["cfd_dem"]["runs"] == 1
    with pytest.raises(FileNotFoundError, match="no benchmark file"):
        measured_runs(cfg, str(tmp_path / "logs"))


@pytest.mark.parametrize("phi, box_length, settings, measured_cpu", [
    # config/paper_cfd_dem_fig3.yaml, L* 32, replicate 0 (commit ae0828f): trilinear kernel on
    # cells of 2 d (the default then) (4096 cells, 18 775 spheres), where the particles dominate
    (0.3, 32, {"kernel": "trilinear", "cell_size": 2.0}, 1061.6),
    # config/study_cfd_dem_settings.yaml's s26_gauss1_cell075, replicate 5 (commit 1f1ed20):
    # the Gaussian of FWHM 1 d on cells of 0.75 d (110 592 cells, 8911 spheres), where the gas
    # is 90% of the run
    (0.1, 36, {"kernel": "gaussian", "kernel_width": 1.0, "cell_size": 0.75}, 491.2),
])
def test_cfd_dem_estimate_follows_the_measured_runs_across_gas_grids(phi, box_length, settings,
                                                                    measured_cpu):
    """The CFD-DEM estimate against the CPU time Snakemake measured for whole runs to t* 500
    (the jobs' benchmark files, 2-core machine): not below it by more than 10%, nor above it by
    more than 35%. Without the gas term the Gaussian run reads 117 s, a quarter of its cost."""
    from hcsflow.backends.cfd_dem.backend import BACKEND
    from hcsflow.backends.cfd_dem.settings import CFDDEMSettings
    from hcsflow.case import RunCase

    case = RunCase(phi=phi, restitution=0.9, re_t0=5.0, box_length=box_length, t_end=500.0)
    est = BACKEND.estimate(case, CFDDEMSettings(**settings)).core_seconds
    assert 0.9 * measured_cpu <= est <= 1.35 * measured_cpu
