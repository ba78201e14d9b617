"""``validate dns-modes``: the resolved fluid's damping of prescribed sphere velocity modes, at a
tiny size (L* 4, 6 nodes per d, phi 0.2: 24 spheres)."""

from __future__ import annotations

import json
import subprocess

import pytest

from hcsflow.backends.dns.modes import measure


@pytest.fixture(scope="module")
def records():
    return [measure(0.2, 4.0, mode, 4.0, resolution=6) for mode in ("shear", "compaction")]


def test_shear_is_damped_less_and_compaction_more_than_at_rest(records):
    """Physics the DNS does not assume: a shear mode drags its fluid along (less power than in
    fluid at rest), a compaction mode drives a counterflow (more)."""
    shear, compaction = records
    assert shear["converged"] and compaction["converged"]
    assert 0.0 < shear["power_ratio"] < 1.0 < compaction["power_ratio"]
    # the continuum's order: shear below, compaction above 1 as well
    assert shear["continuum_ratio"] < 1.0 < compaction["continuum_ratio"]


def test_records_and_command(records, repo, python):
    for r in records:
        assert r["method"] == "dns" and r["settings"]["resolution"] == 6
        assert r["n_particles"] > 10
    proc = subprocess.run([python, "-m", "hcsflow", "validate", "dns-modes", "--phi", "0.2",
                           "--box-length", "4", "--wavelength", "4", "--resolution", "6",
                           "--json"], cwd=repo, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert [r["mode"] for r in out] == ["shear", "compaction"]
    assert out[0]["power_ratio"] == pytest.approx(records[0]["power_ratio"], rel=1e-12)
