"""envs/, the one declaration of the software environment: the Debian list the installer reads,
the Python lock the virtualenv is made from, and the conda file held to that lock."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tomllib
from importlib import metadata
from pathlib import Path

import yaml
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

REPO = Path(__file__).resolve().parents[1]
ENVS = REPO / "envs"


def _lock() -> dict[str, str]:
    pins = {}
    for line in (ENVS / "requirements.lock").read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            name, version = line.split("==")
            pins[canonicalize_name(name)] = version
    return pins


def _debian() -> list[tuple[str, str]]:
    rows = []
    for line in (ENVS / "debian-packages.txt").read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            package, check = line.split()[:2]
            rows.append((package, check))
    return rows


def test_conda_environment_is_the_lock() -> None:
    """environment.yaml installs the lock itself and the package, with the Python the lock was
    made for (3.11, pyproject's floor); conda itself pins nothing else."""
    env = yaml.safe_load((ENVS / "environment.yaml").read_text())
    deps = env["dependencies"]
    conda = [d for d in deps if isinstance(d, str)]
    pip = next(d["pip"] for d in deps if isinstance(d, dict))
    assert conda == ["python=3.11", "pip"]
    assert pip == ["-r requirements.lock", "-e .."]
    assert (ENVS / "requirements.lock").is_file() and (ENVS / ".." / "pyproject.toml").is_file()
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    assert project["requires-python"] == ">=3.11"


def test_lock_satisfies_the_declared_ranges_and_is_what_is_installed() -> None:
    """Every dependency of pyproject.toml (and its test extra) is pinned in the lock within its
    range, and the virtualenv the tests run in holds exactly the lock's versions."""
    pins = _lock()
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    for text in [*project["dependencies"], *project["optional-dependencies"]["test"]]:
        req = Requirement(text)
        name = canonicalize_name(req.name)
        assert name in pins, f"{req.name} is not pinned in envs/requirements.lock"
        assert req.specifier.contains(pins[name]), f"{name}=={pins[name]} not in {req}"
    for name, version in pins.items():
        assert metadata.version(name) == version, name


def test_installer_reads_the_debian_list(tmp_path: Path) -> None:
    """With none of the listed commands or packages present, the installer asks apt-get for
    exactly the packages of envs/debian-packages.txt, in its order (apt-get, dpkg and sudo are
    stand-ins that record what they are asked)."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    log = tmp_path / "apt.log"
    for name, body in (("apt-get", f'echo "$@" >> {log}'), ("dpkg", "exit 1"),
                       ("sudo", '"$@"')):
        path = bin_dir / name
        path.write_text(f"#!/bin/bash\n{body}\n")
        path.chmod(0o755)
    for tool in ("dirname", "id", "bash"):
        os.symlink(subprocess.check_output(["bash", "-c", f"command -v {tool}"], text=True)
                   .strip(), bin_dir / tool)
    os.symlink(sys.executable, bin_dir / "python3")  # a Python that can make a virtualenv
    proc = subprocess.run([str(bin_dir / "bash"), str(REPO / "scripts/install_system_packages.sh")],
                          env={"PATH": str(bin_dir)}, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    calls = log.read_text().splitlines()
    assert calls[0] == "update -qq"
    installed = re.sub(r"^install -y -qq --no-install-recommends ", "", calls[1]).split()
    assert installed == [package for package, _ in _debian()]


def test_every_command_check_names_what_its_package_provides() -> None:
    """Each package checked by a command is one whose command that is, here where they are
    installed (the installer would otherwise reinstall it on every run)."""
    for package, check in _debian():
        if check == "dpkg":
            continue
        found = subprocess.run(["bash", "-c", f"command -v {check}"], capture_output=True,
                               text=True).stdout.strip()
        if not found:
            continue  # not installed on this machine: nothing to compare
        owner = subprocess.run(["dpkg", "-S", os.path.realpath(found)], capture_output=True,
                               text=True).stdout
        assert owner.split(":")[0].strip() == package, (package, check, owner)
