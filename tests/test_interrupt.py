"""Interrupted workflows lose nothing: for each method, the workflow is stopped in the middle of
a run (SIGTERM to Snakemake and all its jobs, as a scheduler does at a time limit or on
``scancel``; or SIGKILL to all of them, as when a node goes away), started again with
``--rerun-incomplete``, and must resume the run from its checkpoint, not redo a run that had
finished, and end with the same run file values and tables as an uninterrupted workflow, bit
for bit. (SIGTERM to Snakemake alone is no interruption: it waits for its running jobs.)"""

from __future__ import annotations

import os
import signal
import subprocess
import time

import numpy as np
import pandas as pd
import pytest
import xarray as xr
import yaml

from tests.markers import needs_liggghts

pytestmark = [pytest.mark.interrupt]

#: per method: the study interrupted (a run of 10-40 s here, checkpoints every 1.2 s of wall
#: time) and a short one that finishes before the interruption. CFD-DEM runs to t* 400: at 200
#: a fresh clone's run once ended while the fast study was still finishing (a run file before
#: the kill).
STUDIES = {
    "cfd_dem": ({"box_length": [5], "t_end": 400.0}, {"box_length": [4], "t_end": 1.0}),
    "dns": ({"box_length": [4], "t_end": 40.0, "settings": {"resolution": 8,
                                                            "output_interval": 0.5}},
            {"box_length": [3], "t_end": 0.25, "settings": {"resolution": 6,
                                                            "output_interval": 0.25}}),
    "tfm": ({"box_length": [7], "t_end": 200.0, "settings": {"output_interval": 0.25}},
            {"box_length": [7], "t_end": 1.0, "settings": {"output_interval": 0.25}}),
}
METHODS = [pytest.param("cfd_dem", marks=needs_liggghts), "dns", "tfm"]


def _config(method: str) -> dict:
    slow, fast = STUDIES[method]
    studies = []
    for name, extra in (("slow", slow), ("fast", fast)):
        study = {"name": name, "method": method, "phi": 0.2, "restitution": 0.9, "re_t0": 5,
                 "replicates": 1, **extra}
        study["settings"] = {**extra.get("settings", {}), "checkpoint_minutes": 0.02}
        studies.append(study)
    return {"seed": 3, "studies": studies}


def _command(repo, python, wd, *extra):
    targets = [f"results/tables/{s}_stability.csv" for s in ("slow", "fast")]
    # 4 cores: the two DNS runs (2 threads each) run side by side, so that the short one has
    # finished while the long one is in the middle
    return [python, "-m", "snakemake", *targets, "--cores", "4", "-s", str(repo / "Snakefile"),
            "--directory", str(wd), "--configfile", str(wd / "study.yaml"), *extra]


def _workdir(tmp_path, name: str, method: str):
    wd = tmp_path / name
    wd.mkdir()
    (wd / "study.yaml").write_text(yaml.safe_dump(_config(method)))
    return wd


def _run_file(wd, method: str, study: str):
    found = sorted((wd / "results/runs" / method / study).rglob("rep0.nc"))
    assert len(found) == 1, found
    return found[0]


def _checkpoints(wd, method: str):
    root = wd / "results/runs" / method / "slow"
    return [*root.rglob("*.ckpt.npz"), *root.rglob("checkpoint.npz")]


def _results(wd, method: str) -> dict:
    out = {}
    with xr.open_dataset(_run_file(wd, method, "slow")) as ds:
        for name, var in ds.data_vars.items():
            out[name] = var.values.copy()
        out["t_star"] = ds.t_star.values.copy()
    for study in ("slow", "fast"):
        out[study] = pd.read_csv(wd / f"results/tables/{study}_stability.csv")
    return out


@pytest.fixture(scope="module")
def reference(repo, python, tmp_path_factory):
    """Uninterrupted workflows, one per method (run on first use)."""
    done: dict[str, dict] = {}

    def get(method: str) -> dict:
        if method not in done:
            wd = _workdir(tmp_path_factory.mktemp("ref"), "wd", method)
            proc = subprocess.run(_command(repo, python, wd), capture_output=True, text=True,
                                  timeout=900)
            assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
            done[method] = _results(wd, method)
        return done[method]

    return get


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
@pytest.mark.parametrize("method", METHODS)
def test_interrupted_workflow_resumes_from_its_checkpoint(method, sig, reference, repo, python,
                                                          tmp_path):
    expected = reference(method)
    wd = _workdir(tmp_path, "wd", method)
    with open(tmp_path / "first.log", "w") as log:
        proc = subprocess.Popen(_command(repo, python, wd), stdout=log,
                                stderr=subprocess.STDOUT, start_new_session=True)
        try:
            deadline = time.monotonic() + 600
            fast_done = wd / "results/tables/fast_stability.csv"
            while not (_checkpoints(wd, method) and fast_done.exists()):
                assert proc.poll() is None, (tmp_path / "first.log").read_text()[-3000:]
                assert time.monotonic() < deadline, "no checkpoint within 600 s"
                time.sleep(0.2)
            time.sleep(1.5)  # a later checkpoint than the first, still in the middle of the run
            assert proc.poll() is None, "the run finished before the interruption: make it longer"
            os.killpg(proc.pid, sig)  # Snakemake and every job at once
            proc.wait(timeout=120)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
    slow_runs = wd / "results/runs" / method / "slow"
    assert not list(slow_runs.rglob("rep0.nc")), "an interrupted run left a run file"
    assert _checkpoints(wd, method), "the checkpoint was lost"
    fast_run = _run_file(wd, method, "fast")
    fast_mtime = fast_run.stat().st_mtime_ns

    # a killed Snakemake leaves its lock: --unlock first, as its message says
    unlock = subprocess.run(_command(repo, python, wd, "--unlock"), capture_output=True,
                            text=True, timeout=300)
    assert unlock.returncode == 0, unlock.stderr[-2000:]
    again = subprocess.run(_command(repo, python, wd, "--rerun-incomplete"),
                           capture_output=True, text=True, timeout=900)
    assert again.returncode == 0, again.stdout[-2000:] + again.stderr[-3000:]
    logs = "".join(p.read_text() for p in (wd / "logs/runs" / method / "slow").rglob("*.log"))
    assert "resumed from" in logs, logs[-2000:]
    assert fast_run.stat().st_mtime_ns == fast_mtime, "a finished run was run again"
    assert not _checkpoints(wd, method), "the checkpoint outlived the finished run"

    got = _results(wd, method)
    for name in ("slow", "fast"):
        pd.testing.assert_frame_equal(got[name], expected[name])
    for name, values in expected.items():
        if isinstance(values, np.ndarray):
            np.testing.assert_array_equal(got[name], values, err_msg=name)
