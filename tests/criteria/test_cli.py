"""``hcsflow criteria`` on the project's own files: the README's examples as written, run in a
directory that holds run files and the final states beside them."""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hcsflow.output import write_run
from hcsflow.snapshot import final_state_path, particle_state, write_state
from tests.test_criteria import T_GRID, linear_crossing, make_run

REPO = Path(__file__).resolve().parents[2]


def _study(root: Path) -> Path:
    """runs/ with 3 sizes x 3 replicates of CFD-DEM, each with its final state beside it, as
    the workflow leaves them."""
    runs = root / "runs"
    runs.mkdir()
    rng = np.random.default_rng(0)
    for size, n_cross in ((8.0, 0), (12.0, 2), (16.0, 3)):
        for rep in range(3):
            ratio = linear_crossing(T_GRID, 5.0 + 4.0 * rep) if rep < n_cross else 0.4
            path = runs / f"L{size:g}_rep{rep}.nc"
            write_run(make_run("cfd_dem", size, rep, ratio_c=ratio), path)
            pos = rng.uniform(0.0, size, (5, 3))
            write_state(particle_state(pos, np.zeros((5, 3)), size, 300.0, {}),
                        final_state_path(path))
    return runs


def _readme_commands() -> list[str]:
    text = (REPO / "README.md").read_text()
    lines = [line.split("  #")[0].strip() for line in text.splitlines()
             if line.startswith(".venv/bin/hcsflow criteria")]
    assert len(lines) >= 4, lines
    return lines


@pytest.mark.parametrize("command", _readme_commands())
def test_readme_criteria_examples_work_as_written(tmp_path: Path, command: str) -> None:
    _study(tmp_path)
    hcsflow = f"{shlex.quote(sys.executable)} -m hcsflow"
    line = re.sub(r"^\.venv/bin/hcsflow", hcsflow, command)
    proc = subprocess.run(["bash", "-c", line], cwd=tmp_path, capture_output=True, text=True,
                          timeout=120, env={"PATH": "/usr/bin:/bin", "PYTHONPATH": str(REPO)})
    assert proc.returncode == 0, proc.stderr
    assert "cfd_dem phi=0.1" in proc.stdout
    assert "skipped 9 final-state file(s)" in proc.stdout
    for name in re.findall(r"--[a-z-]+-csv (\S+)", line):
        table = pd.read_csv(tmp_path / name)
        assert len(table) > 0
    if "--time-csv" in line:
        table = pd.read_csv(tmp_path / re.search(r"--time-csv (\S+)", line).group(1))
        assert {"t_star", "critical_size", "lower", "upper", "phi", "restitution", "re_t0",
                "replicate_rule"} <= set(table.columns)


def test_fraction_rule_on_a_directory_prints_its_verdict(tmp_path: Path) -> None:
    from hcsflow.cli import main

    runs = _study(tmp_path)
    out = tmp_path / "time.csv"
    assert main(["criteria", str(runs), "--t-end", "20", "--replicate-rule", "fraction",
                 "--time-csv", str(out)]) == 0
    table = pd.read_csv(out)
    assert set(table["replicate_rule"]) == {"fraction"}
    # by t* 20: F = 0, 2/3, 1 at L* 8, 12, 16: L*_c = 8 + 0.5/(2/3) * 4 = 11
    assert table["critical_size"].iloc[-1] == pytest.approx(11.0, rel=1e-12)


def test_names_that_match_nothing_are_refused(tmp_path: Path) -> None:
    from hcsflow.cli import main

    _study(tmp_path)
    assert main(["criteria", str(tmp_path / "none" / "*.nc")]) == 2
    assert main(["criteria", str(tmp_path / "missing.nc")]) == 2
    only_final = sorted((tmp_path / "runs").glob("*.final.nc"))
    assert main(["criteria", *map(str, only_final)]) == 2
