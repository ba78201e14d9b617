"""The workflow end to end, for real, in a scratch directory: theory targets and one tiny study
per method, through the shared initial state, the runs, the stability tables, the figures and
the report, which a headless Chromium opens."""

from __future__ import annotations

import json
import subprocess

import pandas as pd
import pytest
import yaml

from tests.markers import needs_liggghts, needs_openfoam

# every test reads the results of the one workflow run (``workdir``), which runs each method
pytestmark = [needs_liggghts, needs_openfoam]

TINY = {
    "seed": 3,
    "studies": [
        {"name": "dem_tiny", "method": "cfd_dem", "phi": 0.2, "restitution": 0.9, "re_t0": 5,
         "box_length": [5, 7], "replicates": 2, "t_end": 2.0},
        {"name": "dns_tiny", "method": "dns", "phi": 0.2, "restitution": 0.9, "re_t0": 5,
         "box_length": [3], "replicates": 1, "t_end": 0.5,
         "settings": {"resolution": 6, "output_interval": 0.25}},
        {"name": "tfm_tiny", "method": "tfm", "phi": 0.2, "restitution": 0.9, "re_t0": 5,
         "box_length": [7], "replicates": 1, "t_end": 1.0,
         "settings": {"output_interval": 0.25}},
    ],
    "figures": {"fig1": {"restitution": [0.9]}, "fig2": {"phi": [0.2], "restitution": [0.9]},
                "fig3": {"phi": 0.2, "restitution": 0.9, "re_t0": 5},
                "snapshot_radius": 1.0},  # below half the DNS box of L* 3
}


def _snakemake(repo, python, wd, *args, timeout=1500):
    return subprocess.run(
        [python, "-m", "snakemake", "--cores", "2", "-s", str(repo / "Snakefile"),
         "--directory", str(wd), *args],
        capture_output=True, text=True, timeout=timeout,
    )


@pytest.fixture(scope="module")
def workdir(repo, python, tmp_path_factory):
    wd = tmp_path_factory.mktemp("wf")
    cfg = wd / "tiny.yaml"
    cfg.write_text(yaml.safe_dump(TINY))
    proc = _snakemake(repo, python, wd, "all", "--configfile", str(cfg))
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return wd


def test_table1_target(workdir):
    df = pd.read_csv(workdir / "results/tables/table1.csv")
    assert len(df) == 18
    row = df[(df.phi == 0.2) & (df.restitution == 0.9) & (df.re_t0 == 5)].iloc[0]
    assert row.t_inf == pytest.approx(223.0, rel=0.005)


def test_figure_and_logs(workdir):
    for name in ("hcst_temperature.png", "hcst_temperature.svg"):
        assert (workdir / "results/figures" / name).stat().st_size > 1000
    assert (workdir / "logs/theory/table1.log").read_text().startswith("Re_T0 = 5")
    assert (workdir / "benchmarks/theory/table1.tsv").exists()


@pytest.mark.parametrize(("study", "method", "n_runs"), [("dem_tiny", "cfd_dem", 4),
                                                          ("dns_tiny", "dns", 1),
                                                          ("tfm_tiny", "tfm", 1)])
def test_every_method_runs_and_is_reduced(workdir, study, method, n_runs):
    runs = sorted(p for p in (workdir / "results/runs" / method / study).glob("*/rep*.nc")
                  if not p.name.endswith(".final.nc"))
    assert len(list((workdir / "results/runs" / method / study).glob("*/rep*.final.nc"))) == n_runs
    assert len(runs) == n_runs
    sizes = pd.read_csv(workdir / f"results/tables/{study}_stability.csv")
    assert set(sizes["method"]) == {method}
    # A known answer: t* <= 2 is far too short for any instability, so every size is stable,
    # and no onset time is the first output (the old shell averages called most unstable).
    assert (sizes["state"] == "stable").all(), sizes
    assert not sizes["t_c_flag"].isin(["counted_at_start"]).any()
    assert set(sizes["spectrum"]) == {"sum"}
    if method == "tfm":  # the filtered field's spectral ratios start above 1: no onset times
        assert set(sizes["t_c_flag"]) == {"starts_above"} and sizes["t_c"].isna().all()
        assert "information only" in sizes["onset_note"].iloc[0]
    else:  # particles: a homogeneous state reads R1/R2 and P1/P2 well below 1
        assert (sizes["R1R2_t0"] < 1.0).all() and (sizes["P1P2_t0"] < 1.0).all()
    summary = pd.read_csv(workdir / f"results/tables/{study}_critical_size.csv")
    assert len(summary) == 1 and summary["status"].iloc[0] == "all_stable"
    assert summary["replicate_rule"].iloc[0] == {"dns": "any"}.get(method, "mean")


@pytest.mark.parametrize(("study", "rule"), [("dem_tiny", "mean"), ("dns_tiny", "any"),
                                           ("tfm_tiny", "mean")])
def test_time_tables_under_both_rules(workdir, study, rule):
    """Every study gets L*_c(t*) under its rule and the fraction rule, the onset times with the
    censored replicates and the fractions clustered: at t* <= 2 nothing has clustered, so F = 0
    at every size and every size is stable at every t*."""
    table = pd.read_csv(workdir / f"results/tables/{study}_critical_size_time.csv")
    assert set(table["replicate_rule"]) == {rule, "fraction"}
    assert set(table["status"]) == {"all_stable"}
    onsets = pd.read_csv(workdir / f"results/tables/{study}_onsets.csv")
    assert not onsets["observed"].any() and onsets["censored_at"].notna().all()
    fractions = pd.read_csv(workdir / f"results/tables/{study}_fraction_clustered.csv")
    assert (fractions["fraction"] == 0.0).all()


def test_paper_scale_reduction_writes_the_time_tables(repo, python, workdir, tmp_path):
    """scripts/reduce_paper_scale.py on the CFD-DEM study: the workflow's tables, L*_c(t*),
    the onsets, the fractions and the L*_c(t*) figure, with the config and commit."""
    cfg = tmp_path / "dem.yaml"
    cfg.write_text(yaml.safe_dump({**TINY, "studies": TINY["studies"][:1]}))
    out = tmp_path / "reduced"
    proc = subprocess.run([python, str(repo / "scripts/reduce_paper_scale.py"),
                           str(workdir / "results"), "--config", str(cfg), "--commit", "abc123",
                           "--out", str(out)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for name in ("critical_size", "stability", "critical_size_time", "onsets",
                 "fraction_clustered"):
        assert (out / "tables" / f"dem_tiny_{name}.csv").is_file(), name
    assert (out / "critical_size_time_cfd_dem.png").stat().st_size > 5000
    assert '"commit": "abc123"' in (out / "provenance_cfd_dem.json").read_text()

    # --only: a second study whose run files are gone keeps its tables and its commit
    tables = out / "tables"
    for name in ("critical_size", "stability", "critical_size_time"):
        table = pd.read_csv(tables / f"dem_tiny_{name}.csv")
        if "phi" in table:  # another condition: the figures take one study per condition
            table["phi"] = 0.3
        table.to_csv(tables / f"dem_gone_{name}.csv", index=False)
    gone = {**TINY["studies"][0], "name": "dem_gone", "phi": 0.3}
    cfg.write_text(yaml.safe_dump({**TINY, "studies": [TINY["studies"][0], gone]}))
    prov = out / "provenance_cfd_dem.json"
    prov.write_text(prov.read_text().replace('"commit": "abc123"', '"commit": "old456"'))
    reduce = [python, str(repo / "scripts/reduce_paper_scale.py"), str(workdir / "results"),
              "--config", str(cfg), "--commit", "new789", "--out", str(out)]
    proc = subprocess.run([*reduce, "--only", "dem_tiny"], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    provenance = json.loads(prov.read_text())
    assert provenance["commits"] == {"dem_tiny": "new789", "dem_gone": "old456"}
    assert provenance["reduced"] == ["dem_tiny"]
    # without its tables, the kept study is named before anything is written
    (tables / "dem_gone_critical_size_time.csv").unlink()
    proc = subprocess.run([*reduce, "--only", "dem_tiny"], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode != 0 and "dem_gone" in proc.stderr


def test_same_initial_state_feeds_every_method(workdir):
    """Both studies share seed 3: (phi 0.2, L* 7, replicate 0) is one file read by both methods."""
    import xarray as xr

    case = "phi0.2_e0.9_re5_L7/rep0.nc"
    dem = xr.open_dataset(workdir / "results/runs/cfd_dem/dem_tiny" / case).attrs
    tfm = xr.open_dataset(workdir / "results/runs/tfm/tfm_tiny" / case).attrs
    name = "phi0.2_L7_seed3_rep0.nc"
    assert dem["initial_state"].endswith(name)
    assert tfm["initial"].endswith(name)
    # CFD-DEM: L* 5 and 7, replicates 0 and 1; DNS: L* 3; the TFM run reads a CFD-DEM one
    assert len(list((workdir / "results/initial").glob("*.nc"))) == 5


def test_dry_run_after_run_has_nothing_to_do(repo, python, workdir):
    proc = _snakemake(repo, python, workdir, "-n", "--configfile", str(workdir / "tiny.yaml"),
                      timeout=300)
    assert proc.returncode == 0
    assert "Nothing to be done" in proc.stdout + proc.stderr


FIGURES = ["fig1_critical_size_phi", "fig2_critical_size_re", "fig3_onset_times",
           "critical_size_time", "snapshot_dns", "snapshot_cfd_dem", "snapshot_tfm"]


def test_figures_are_drawn(workdir):
    for name in FIGURES:
        assert (workdir / "results/figures" / f"{name}.png").stat().st_size > 5000, name
    for name in FIGURES[:4]:
        assert (workdir / "results/figures" / f"{name}.svg").exists()
    diagnostics = sorted((workdir / "results/figures/diagnostics").rglob("*.png"))
    assert [p.parent.name for p in diagnostics] == ["dem_tiny", "dns_tiny", "tfm_tiny"]
    for method, suffix in (("dns", "vtp"), ("cfd_dem", "vtp"), ("tfm", "vti")):
        assert (workdir / f"results/figures/snapshot_{method}_vtk/state.{suffix}").exists()
    fig1 = pd.read_csv(workdir / "results/figures/fig1_critical_size_phi.csv")
    assert set(fig1["method"]) == {"dns", "cfd_dem", "tfm"}


@pytest.fixture(scope="module")
def report(repo, python, workdir):
    proc = _snakemake(repo, python, workdir, "--report", "results/report.html", "--configfile",
                      str(workdir / "tiny.yaml"), timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return workdir / "results/report.html"


def _chromium():
    import shutil

    return shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.mark.skipif(_chromium() is None, reason="needs Debian's chromium")
def test_report_opens_in_chromium_with_every_figure(report, tmp_path):
    """Snakemake's report, rendered by a headless Chromium (its scripts run): the page holds
    Table 1, the figures, the diagnostics, the 3D pictures and the stability tables."""
    proc = subprocess.run(
        [_chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
         "--no-first-run", "--disable-background-networking", "--disable-component-update",
         "--disable-sync", f"--user-data-dir={tmp_path / 'profile'}",
         "--virtual-time-budget=20000", "--dump-dom", report.as_uri()],
        capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    dom = proc.stdout
    assert len(dom) > 10000
    for name in (*FIGURES, "table1.csv", "dem_tiny_stability.csv", "tfm_tiny_critical_size.csv"):
        assert name in dom, name


def test_a_sensitivity_study_of_the_same_condition_is_left_out_of_the_figures(repo, python,
                                                                              tmp_path):
    """Two studies of one condition (a setting changed in the second) and one at another rho*
    (the gas off): all get their tables, the figures draw the first only (they show one L*_c
    per condition and one rho*; before, the figure rules stopped on the repeated condition or
    the second rho* after every run had finished)."""
    cfg = {"studies": [
        {"name": "base", "method": "tfm", "phi": 0.2, "restitution": 0.9, "re_t0": 5,
         "box_length": [7], "replicates": 1, "t_end": 1.0},
        {"name": "variant", "method": "tfm", "phi": 0.2, "restitution": 0.9, "re_t0": 5,
         "box_length": [7], "replicates": 1, "t_end": 1.0,
         "settings": {"filter_width_meaning": "sigma"}},
        {"name": "gas_off", "method": "tfm", "phi": 0.2, "restitution": 0.9, "re_t0": 1,
         "rho_star": 1.0e12, "box_length": [7], "replicates": 1, "t_end": 1.0},
    ], "figures": {"fig1": {"restitution": [0.9]}, "fig2": {"phi": [0.2], "restitution": [0.9]},
                   "fig3": {"phi": 0.2, "restitution": 0.9, "re_t0": 5}}}
    cfgfile = tmp_path / "two.yaml"
    cfgfile.write_text(yaml.safe_dump(cfg))
    proc = _snakemake(repo, python, tmp_path, "all", "-n", "-p", "--configfile", str(cfgfile),
                      timeout=300)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-3000:]
    assert "results/tables/variant_critical_size.csv" in out  # its tables are made
    figure = [line for line in out.splitlines() if "figure stability" in line]
    assert figure and "base_critical_size.csv" in figure[0]
    assert "variant_critical_size.csv" not in figure[0]
    assert "gas_off_critical_size.csv" not in figure[0]  # another rho*: its tables only
    assert "results/tables/gas_off_critical_size.csv" in out
