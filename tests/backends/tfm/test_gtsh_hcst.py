"""GTSH solver: the uniform state follows the homogeneous cooling state's closed form.

``--initial uniform`` on 5^3 cells to t* = 50: the mass-weighted mean Theta against
:func:`hcsflow.kinetic.hcst.temperature_ratio` (``dy/dt* = -A y^(3/2) - B y``). Measured largest
deviations over t* in [0, 50] (first-order implicit sinks, steps of 0.02): 0.17% (phi 0.2, e 0.9,
Re_T0 5), 0.52% (phi 0.3, e 0.8, Re_T0 5), 0.05% (phi 0.1, e 0.9, Re_T0 30, k_form sqrt_phi).
The closed form is :mod:`hcsflow.kinetic.hcst` (its own Haff coefficient and ``R_diss``, pinned
to the paper's Table 1 in ``tests/kinetic/test_hcst.py``), not the solver's closure code.
"""

from __future__ import annotations

import numpy as np
import pytest

from hcsflow.backends.tfm.gtsh.run import run_gtsh
from hcsflow.backends.tfm.settings import TfmSettings
from hcsflow.case import RunCase
from hcsflow.kinetic import hcst


@pytest.mark.parametrize(("phi", "restitution", "re_t0", "k_form"), [
    (0.2, 0.9, 5.0, "mfix_exa"), (0.3, 0.8, 5.0, "mfix_exa"), (0.1, 0.9, 30.0, "sqrt_phi"),
    (0.1, 0.9, 5.0, "mfix_21_3")])
def test_uniform_state_follows_the_hcst_closed_form(tmp_path, phi, restitution, re_t0, k_form):
    from hcsflow.output import read_run

    case = RunCase(phi, restitution, re_t0, 5.0, 50.0)
    settings = TfmSettings(n_modes=2, output_interval=2.5, k_form=k_form)
    ds = read_run(run_gtsh(case, settings, tmp_path / "u.nc", initial="uniform",
                           progress=None))
    exact = hcst.temperature_ratio(ds["t_star"].values, phi, restitution, re_t0,
                                     k_form=k_form)
    assert exact[-1] < 0.06  # the state has cooled a lot by t* = 50
    np.testing.assert_allclose(ds["T_ratio"].values, exact, rtol=0.01)  # target 1%
    assert np.all(ds["dphi_max"].values == 0.0)  # uniform stays uniform
    assert ds.attrs["solver"] == "gtsh" and ds.attrs["tfm.solver"] == "gtsh"
