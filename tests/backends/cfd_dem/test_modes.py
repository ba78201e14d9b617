"""``validate cfd-dem-modes``: the CFD-DEM gas's damping of prescribed particle velocity modes.

On a regular lattice (one particle at every cell centre) the CFD-DEM's gas is the two-fluid
continuum of :mod:`hcsflow.modes` discretised, so its power ratio must be the closed form derived
there by hand (shear and compaction, with and without the pressure-gradient force) up to the
coupling step's splitting; with the run's coupling step the compaction's counterflow is seen
reduced by exactly 1/(1 + drag_step) (the implicit drag pulls the gas towards the particles
within the step before the projection restores the counterflow)."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

from hcsflow.backends.cfd_dem.modes import measure
from hcsflow.backends.cfd_dem.settings import CFDDEMSettings

L, H = 16.0, 2.0
#: The cell-wise trilinear kernel on cells of H: the discretised two-fluid continuum these
#: tests compare with (the default Gaussian filters the mode as well).
TRILINEAR = {"kernel": "trilinear", "cell_size": H}


def _lattice() -> tuple[np.ndarray, float]:
    c = (np.arange(int(L / H)) + 0.5) * H
    x = np.stack(np.meshgrid(c, c, c, indexing="ij"), -1).reshape(-1, 3)
    return x, len(x) * np.pi / 6.0 / L**3


@pytest.mark.parametrize("pressure_force", [True, False])
@pytest.mark.parametrize("mode", ["shear", "compaction"])
@pytest.mark.parametrize("wavelength", [16.0, 8.0])
def test_regular_lattice_is_the_continuum(pressure_force, mode, wavelength):
    """Small coupling step (dt 0.002, drag_step 1e-3): within 0.2% of the closed form
    (measured 0.01-0.1%)."""
    x, phi = _lattice()
    settings = CFDDEMSettings.from_mapping({"pressure_force": pressure_force,
                                            "gas_advection": False, **TRILINEAR})
    r = measure(phi, L, mode, wavelength, settings=settings, positions=x, tol=1e-10, dt=0.002)
    assert r["converged"]
    assert r["power_ratio"] == pytest.approx(r["continuum_ratio"], rel=2e-3)


@pytest.mark.parametrize(("pressure_force", "tol"), [(False, 2e-3), (True, 5e-3)])
def test_the_coupling_step_reduces_the_counterflow_by_its_drag_step(pressure_force, tol):
    """At the run's coupling step (dt_cfd 0.095 here, drag_step 0.044) the compaction mode is
    seen at the continuum value over 1 + drag_step: the drag alone within 3e-5; with the
    pressure-gradient force, whose reaction also passes the implicit update, 0.3% further
    below (measured)."""
    x, phi = _lattice()
    settings = CFDDEMSettings.from_mapping({"gas_advection": False,
                                            "pressure_force": pressure_force, **TRILINEAR})
    r = measure(phi, L, "compaction", 16.0, settings=settings, positions=x, tol=1e-10)
    assert r["drag_step"] > 0.03
    assert r["power_ratio"] == pytest.approx(r["continuum_ratio"] / (1.0 + r["drag_step"]),
                                             rel=tol)


def test_command_prints_one_json_list(repo, python):
    proc = subprocess.run([python, "-m", "hcsflow", "validate", "cfd-dem-modes", "--phi", "0.2",
                           "--box-length", "6", "--wavelength", "6", "--json"], cwd=repo,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    records = json.loads(proc.stdout)
    assert [r["mode"] for r in records] == ["shear", "compaction"]
    for r in records:
        assert set(r) >= {"method", "mode", "phi", "box_length", "wavelength", "settings",
                          "power_ratio", "continuum_ratio"}
        assert r["method"] == "cfd_dem" and r["settings"]["kernel"] == "gaussian"  # default
    assert 0.0 < records[0]["power_ratio"] < 1.0 < records[1]["power_ratio"]
    bad = subprocess.run([python, "-m", "hcsflow", "validate", "cfd-dem-modes", "--box-length",
                          "6", "--wavelength", "4"], cwd=repo, capture_output=True, text=True,
                         timeout=120)
    assert bad.returncode == 2 and "wavelength" in bad.stderr
