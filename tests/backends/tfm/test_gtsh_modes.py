"""GTSH solver against its own linear stability theory: a small-amplitude shear mode and a
small-amplitude density (clustering) mode, each seeded at the box's first wavenumber on the
uniform HCSt (:mod:`hcsflow.backends.tfm.gtsh.modes`), grow or decay at the rate of
:func:`hcsflow.kinetic.linear_stability.integrate_mode` from the same seed, within 10% (the issue's
target). Measured (cells of 1 d, t* in [0, 2] and [2, 10]): shear 1.5% and 1.8% (decaying,
phi 0.3, L* 12), 0.4% (L* 24); density 1.7% and 2.3% (decaying, phi 0.2, e 0.9, L* 12), 0.9% and
0.9% (growing, phi 0.3, e 0.8, L* 24), 1.3% and 1.9% (growing, phi 0.2, e 0.5, Re_T0 30, to t* 5).
The residual is the grid's: the discrete Laplacian's ``k^2 (1 - (k h)^2/12)``.

Late time (the regime of the t* 200 verdicts): the same modes seeded on the HCSt at t* 100 and
followed to t* 200 at phi 0.2, e 0.9, Re_T0 5, where the thermal drag's ``gamma/m`` grows from
0.15 to 0.75 of the collision frequency ``nu_eta`` (computed from the GTSH coefficients at the
HCSt temperatures 6.4e-4 and 2.5e-5). Measured (cells of 1 d, windows 100-120, 120-200):
shear (L* 12, decaying) 2.2% and 2.2%; density (L* 16, growing: the clustering mode) 0.6% and
0.2%, its temperature and velocity parts within 0.7%; amplitudes within 0.7% throughout. This
checks the solver's discretisation and time stepping against the linear equations in the
drag-dominated regime; both use the closures of :mod:`hcsflow.kinetic.gtsh`, so it is not a
check of the closures themselves (the tests of :mod:`tests.kinetic` are).
"""

from __future__ import annotations

import numpy as np
import pytest

from hcsflow.backends.tfm.gtsh.modes import measure_mode
from hcsflow.backends.tfm.settings import TfmSettings
from hcsflow.case import RunCase

CASES = [
    # mode, phi, e, Re_T0, L*, t_end, sign of the solids-fraction (or velocity) rate
    ("transverse", 0.3, 0.8, 5.0, 12.0, 10.0, -1),
    ("longitudinal", 0.2, 0.9, 5.0, 12.0, 10.0, -1),
    ("longitudinal", 0.3, 0.8, 5.0, 24.0, 10.0, +1),
    ("longitudinal", 0.2, 0.5, 30.0, 12.0, 5.0, +1),
]


@pytest.mark.parametrize(("mode", "phi", "restitution", "re_t0", "box_length", "t_end", "sign"),
                         CASES)
def test_seeded_mode_grows_at_the_linear_rate(mode, phi, restitution, re_t0, box_length, t_end,
                                              sign):
    case = RunCase(phi, restitution, re_t0, box_length, t_end)
    times = np.linspace(0.0, t_end, 6)
    m = measure_mode(mode, case, TfmSettings(), times)
    main = "velocity" if mode == "transverse" else "solids_fraction"
    for t1, t2 in ((0.0, times[1]), (times[1], t_end)):
        for field in m.simulated:
            sim, theory = m.rates(field, t1, t2)
            assert sim == pytest.approx(theory, rel=0.10), (field, t1, t2)
    # the mode grows or decays as the theory says, and stays the theory's mode throughout
    assert np.sign(m.rates(main, 0.0, t_end)[0]) == sign
    for field in m.simulated:
        np.testing.assert_allclose(m.simulated[field], m.theory[field], rtol=0.07)


LATE_CASES = [
    # mode, L*, sign of the main rate (phi 0.2, e 0.9, Re_T0 5, t* 100 -> 200)
    ("transverse", 12.0, -1),
    ("longitudinal", 16.0, +1),
]


@pytest.mark.parametrize(("mode", "box_length", "sign"), LATE_CASES)
def test_seeded_mode_follows_the_linear_theory_late_in_the_drag_dominated_regime(
        mode, box_length, sign):
    case = RunCase(0.2, 0.9, 5.0, box_length, 200.0)
    times = np.linspace(100.0, 200.0, 6)
    m = measure_mode(mode, case, TfmSettings(), times)
    main = "velocity" if mode == "transverse" else "solids_fraction"
    for t1, t2 in ((100.0, 120.0), (120.0, 200.0)):
        for field in ((main, "temperature") if mode == "longitudinal" else (main,)):
            sim, theory = m.rates(field, t1, t2)
            assert sim == pytest.approx(theory, rel=0.10), (field, t1, t2)
    assert np.sign(m.rates(main, 100.0, 200.0)[0]) == sign
    for field in m.simulated:
        np.testing.assert_allclose(m.simulated[field], m.theory[field], rtol=0.05)


def test_the_gas_stress_shifts_the_shear_rate_as_the_linear_theory_says():
    """``tfm.gas_stress``: the solver's shear-mode rate with MFiX's gas stress (no ``eps_g``) minus
    the rate with the volume-averaged one equals the same difference of the linear theory
    (whose 2x2 matrix is checked against the hand-derived formula in
    ``tests/kinetic/test_linear_stability.py``) within 10%; measured 2.4% (phi 0.3, e 0.8,
    L* 12, t* 0-10: 5.2e-5 against 5.4e-5). The difference is 0.06% of the rate: the gas
    stress barely matters for the solids' modes at these conditions."""
    case = RunCase(0.3, 0.8, 5.0, 12.0, 10.0)
    times = np.linspace(0.0, 10.0, 6)
    sim, theory = {}, {}
    for gas_stress in ("volume_averaged", "mfix"):
        m = measure_mode("transverse", case, TfmSettings(gas_stress=gas_stress), times)
        sim[gas_stress], theory[gas_stress] = m.rates("velocity", 0.0, 10.0)
    d_sim = sim["mfix"] - sim["volume_averaged"]
    d_theory = theory["mfix"] - theory["volume_averaged"]
    assert d_theory < 0.0  # the larger gas viscosity damps the shear mode more
    assert d_sim == pytest.approx(d_theory, rel=0.10)


def test_unknown_mode_is_refused():
    with pytest.raises(ValueError, match="mode = 'sound'"):
        measure_mode("sound", RunCase(0.2, 0.9, 5.0, 6.0, 1.0), TfmSettings(), [0.0, 1.0])
