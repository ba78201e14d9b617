"""GTSH solver: the thermal drag is local. In a non-uniform state (the filtered particle state),
the damping of granular energy that a step applies in every cell equals GTSH's
``2 gamma/m = 36 R_diss(phi, Re_T)/(rho* Re_T0)`` with that cell's own ``phi`` and
``Re_T = Re_T0 sqrt(Theta)`` (:func:`hcsflow.kinetic.hcst.r_diss`, written independently of the
closures
module), and the terms of the step's energy budget add up to the change of ``(3/2) phi Theta``.
This is a check of the wiring (the solver applies the local rate), not of ``R_diss`` itself,
which ``tests/kinetic/test_hcst.py`` pins to the paper's Table 1 and to MFiX 21.3's forms.
"""

from __future__ import annotations

import numpy as np
import pytest

from hcsflow.backends.tfm.fields import load_initial_fields
from hcsflow.backends.tfm.gtsh.energy import TERMS
from hcsflow.backends.tfm.gtsh.run import model_constants, numerics
from hcsflow.backends.tfm.gtsh.state import initial_state
from hcsflow.backends.tfm.gtsh.stepping import Stepper
from hcsflow.backends.tfm.settings import TfmSettings
from hcsflow.case import RunCase
from hcsflow.kinetic import hcst


@pytest.mark.parametrize("k_form", ["mfix_exa", "sqrt_phi", "mfix_21_3"])
def test_thermal_damping_is_r_diss_of_each_cell(k_form):
    case = RunCase(0.25, 0.8, 5.0, 8.0, 1.0, seed=5)
    settings = TfmSettings(k_form=k_form, filter_width=2.0)
    state = initial_state(load_initial_fields("particles", case, settings))
    stepper = Stepper(state.n, model_constants(case, settings), numerics(case, settings))
    clos = stepper.closures(state)
    dt, _ = stepper.stable_time_step(state, clos)
    new, info = stepper.step(state, clos, dt)
    # a non-uniform state: phi and Theta vary from cell to cell
    assert np.ptp(state.phi) / case.phi > 0.3 and np.ptp(state.theta) > 0.1

    rate = -info.budget["thermal_drag"] / (1.5 * new.phi * new.theta)
    expected = 36.0 * hcst.r_diss(state.phi, case.re_t0 * np.sqrt(state.theta), k_form,
                                    settings.eps_m) / (case.rho_star * case.re_t0)
    np.testing.assert_allclose(rate, expected, rtol=1e-12)
    # and not a uniform correction: the cells' rates spread around the rate at the mean phi
    at_mean = 36.0 * hcst.r_diss(case.phi, case.re_t0, k_form) / (case.rho_star * case.re_t0)
    assert np.ptp(rate) / at_mean > 0.1  # measured 0.043 to 0.095 around 0.061

    # the budget is what the step applied: its terms add up to the change of (3/2) phi Theta
    change = 1.5 * (new.phi * new.theta - state.phi * state.theta) / dt
    total = sum(info.budget[name] for name in TERMS)
    scale = np.max(np.abs(info.budget["thermal_drag"])) + np.max(np.abs(change))
    assert np.max(np.abs(total - change)) < 1e-12 * scale  # measured 1.6e-15 relative
