"""The code base stays ruff clean (the project's convention, checked with every test run)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest


def test_ruff_clean(repo):
    ruff = shutil.which("ruff") or str(Path(sys.executable).with_name("ruff"))
    if not Path(ruff).exists():
        pytest.skip("ruff is not installed in this environment")
    proc = subprocess.run([ruff, "check", "hcsflow", "tests", "scripts"], cwd=repo,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr


#: The longest a module of the package may be (CONTRIBUTING.md: split a module by concept).
MAX_MODULE_LINES = 700


def test_no_module_over_the_limit(repo):
    long = {str(p.relative_to(repo)): n for p in sorted((repo / "hcsflow").rglob("*.py"))
            if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES}
    assert long == {}
