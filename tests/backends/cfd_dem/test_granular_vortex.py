"""The granular limit of the linear theory against a DEM measurement (another method, not the
closure code): the vortex (shear) instability of the granular HCS.

LIGGGHTS with the paper's contact (eqs. 1-2), the gas off (``--granular``), phi 0.3, e 0.7,
where the GTSH linear theory puts the granular vortex size at L*_vv = 6.85
(:func:`hcsflow.kinetic.linear_stability.critical_sizes`; GD99 gives the same within 0.35%,
``tests/kinetic/test_linear_stability.py``). Mitrano et al. (2011) found kinetic theory and MD to
agree for this mode. A box above the size (L* 10) must grow its first transverse momentum shell
relative to the temperature at the theory's rate and reach P1/P2 = 1; a box below it (L* 6) must
not reach 1. Measured in ``config/study_granular_vortex.yaml`` (5 replicates, t* 100): L* 10
grows by g(5) = 1.48-1.72 per replicate against the theory's 2 int s dt = 1.77 and every
replicate crosses P1/P2 = 1 by t* 20 (1.43-2.15); L* 6 stays at the noise level (P1/P2 at most
0.68), as L* 4. Tolerances: 25% on the growth (the replicates' spread and the nonlinear
saturation that starts by t* 10), the crossing as measured.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from hcsflow.kinetic import gtsh
from hcsflow.kinetic import linear_stability as ls
from hcsflow.output import read_run
from tests.markers import needs_liggghts

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

PHI, E, T_END = 0.3, 0.7, 20.0


def _granular_runs(tmp_path, box_length: float, replicates: int):
    procs, outs = [], []
    for k in range(replicates):
        out = tmp_path / f"L{box_length:g}_rep{k}.nc"
        cmd = [sys.executable, "-m", "hcsflow", "run", "cfd-dem", "--out", str(out),
               "--phi", str(PHI), "--restitution", str(E), "--box-length", str(box_length),
               "--t-end", str(T_END), "--seed", "2026", "--replicate", str(k), "--granular"]
        procs.append(subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                      text=True))
        outs.append(out)
    for p in procs:
        log = p.communicate(timeout=900)[0]
        assert p.returncode == 0, log[-3000:]
    return [read_run(o) for o in outs]


def _growth(ds, t: float) -> float:
    """``ln[(P1_trans/T)(t)/(P1_trans/T)(0)]``."""
    j = int(np.argmin(np.abs(ds["t_star"].values - t)))
    p1 = ds["P_trans"].sel(mode=1).values
    temp = ds["T_ratio"].values
    return math.log((p1[j] / temp[j]) / (p1[0] / temp[0]))


def test_theory_puts_the_granular_vortex_size_between_the_boxes():
    """The precondition of the DEM test below (the boxes of 6 and 10 d straddle the theory's
    size), not a check of the theory: that is Garzo (2005) in
    ``tests/kinetic/test_linear_stability.py`` and the DEM test itself."""
    params = gtsh.GtshParameters(E, 1e12, 1.0)
    assert ls.critical_sizes(PHI, params, theta=1.0)[0] == pytest.approx(6.85, abs=0.01)


@needs_liggghts
def test_dem_vortex_grows_above_the_linear_size_at_its_rate_and_not_below(tmp_path):
    params = gtsh.GtshParameters(E, 1e12, 1.0)
    big = _granular_runs(tmp_path, 10.0, 2)
    small = _granular_runs(tmp_path, 6.0, 2)
    t, cum = ls.integrated_growth(2.0 * math.pi / 10.0, 5.0, PHI, params, n_times=101)
    theory = 2.0 * float(cum[-1])  # 1.77
    assert theory == pytest.approx(1.77, abs=0.01)
    for ds in big:
        assert ds.attrs["granular"] == 1
        assert _growth(ds, 5.0) == pytest.approx(theory, rel=0.25)
        ratio = ds["P"].sel(mode=1).values / ds["P"].sel(mode=2).values
        assert ratio.max() >= 1.0, ratio.max()
    for ds in small:
        ratio = ds["P"].sel(mode=1).values / ds["P"].sel(mode=2).values
        assert ratio.max() < 1.0, ratio.max()
