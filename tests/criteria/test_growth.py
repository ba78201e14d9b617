"""Growth rates of R1 and P1 (hcsflow.criteria.growth): the fit against an independent
least-squares routine, the window, the per-size interval, and a seeded KT-TFM mode."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from hcsflow.criteria import assess
from hcsflow.criteria.growth import fit_growth, size_growth
from hcsflow.output import SPECTRUM_VARIABLES, run_dataset
from tests.test_criteria import T_GRID, linear_crossing, make_run


def test_fit_is_least_squares_of_the_logarithm() -> None:
    """Rate and standard error equal scipy.stats.linregress on ln y (another implementation);
    an exact exponential gives its rate to round-off."""
    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 100.0, 201)
    y = 3e-4 * np.exp(0.037 * t + rng.normal(0.0, 0.1, t.size))
    fit = fit_growth(t, y, 20.0, 70.0)
    sel = (t >= 20.0) & (t <= 70.0)
    ref = stats.linregress(t[sel], np.log(y[sel]))
    assert fit.rate == pytest.approx(ref.slope, rel=1e-12)
    assert fit.stderr == pytest.approx(ref.stderr, rel=1e-10)
    assert fit.n_points == int(sel.sum()) and fit.t_start == 20.0 and fit.t_stop == 70.0
    assert fit.intercept == pytest.approx(ref.intercept, rel=1e-10)
    exact = fit_growth(t, np.exp(-0.01 * t), 0.0, 100.0)
    assert exact.rate == pytest.approx(-0.01, rel=1e-12) and exact.stderr < 1e-12
    assert math.isnan(fit_growth(t, y, 50.0, 50.4).rate)  # fewer than 3 points


def _growing_run(size: float, rep: int, rate: float, t_vv: float):
    """R1 grows as exp(rate t), P1 as exp(rate/2 t); P1/P2 crosses 1 at t_vv."""
    run = make_run("cfd_dem", size, rep, ratio_c=0.5)
    ratio_vv = linear_crossing(T_GRID, t_vv)
    for name in SPECTRUM_VARIABLES:
        values = run[name].values.copy()
        if name.startswith("R"):
            values[:, 0] = 1e-3 * np.exp(rate * T_GRID)
            values[:, 1] = values[:, 0] / 0.5
        else:
            values[:, 0] = 2e-3 * np.exp(0.5 * rate * T_GRID)
            values[:, 1] = values[:, 0] / ratio_vv
        run[name] = (run[name].dims, values, run[name].attrs)
    return run


def test_rates_in_the_tables_and_their_interval() -> None:
    rates = [0.010, 0.012, 0.014]
    runs = [_growing_run(20.0, k, r, 40.0 + 10.0 * k) for k, r in enumerate(rates)]
    result = assess(runs, growth_window=30.0)
    reps = result.replicates
    np.testing.assert_allclose(reps["R1_rate"], rates, rtol=1e-9)
    np.testing.assert_allclose(reps["P1_rate"], 0.5 * np.array(rates), rtol=1e-9)
    np.testing.assert_allclose(reps["growth_t_start"], reps["t_vv"], rtol=0)
    np.testing.assert_allclose(reps["growth_t_stop"], reps["t_vv"] + 30.0, rtol=0)
    assert set(reps["growth_flag"]) == {"after_t_vv"}
    row = result.sizes.iloc[0]
    half = stats.t.ppf(0.95, 2) * np.std(rates, ddof=1) / math.sqrt(3)
    assert row["R1_rate"] == pytest.approx(0.012, rel=1e-9)
    assert row["R1_rate_lower"] == pytest.approx(0.012 - half, rel=1e-9)
    assert row["R1_rate_upper"] == pytest.approx(0.012 + half, rel=1e-9)
    # a run without a vortex onset has no window
    quiet = assess([make_run("cfd_dem", 20.0, 0)]).replicates.iloc[0]
    assert quiet["growth_flag"] == "no_vortex_onset" and math.isnan(quiet["R1_rate"])


def test_single_replicate_interval_is_its_own_fit() -> None:
    rows = [{"R1_rate": 0.02, "R1_rate_se": 0.001, "P1_rate": np.nan, "P1_rate_se": np.nan,
             "R1_rate_theory": np.nan}]
    out = size_growth(rows, 0.9)
    z = stats.norm.ppf(0.95)
    assert out["R1_rate_lower"] == pytest.approx(0.02 - z * 0.001, rel=1e-12)
    assert math.isnan(out["P1_rate"]) and out["P1_rate_replicates"] == 0


def test_seeded_tfm_mode_grows_at_the_linear_rate() -> None:
    """A small density (clustering) mode seeded at the first wavenumber of the uniform HCSt
    (phi 0.3, e 0.8, Re_T0 5, L* 24, where it grows), followed by the GTSH solver to t* 10:
    the growth rate of R1 = A^2 fitted by the tables' routine over t* 2-10 (the KT-TFM window,
    ending at t_end) matches the rate fitted alike to the linear theory integrated from the same
    seed (hcsflow.kinetic.linear_stability.integrate_mode) within 10% (measured 1.1%). The tables'
    own
    theory column is the quasi-static rate at the window's middle (measured 9% above here: the
    rate falls from 0.17 to 0.06 over the window, and the mode lags its quasi-static value)."""
    from hcsflow.backends import BACKENDS
    from hcsflow.backends.tfm.gtsh.modes import measure_mode
    from hcsflow.backends.tfm.settings import TfmSettings
    from hcsflow.case import RunCase

    case = RunCase(0.3, 0.8, 5.0, 24.0, 10.0)
    t = np.linspace(0.0, 10.0, 11)
    mode = measure_mode("longitudinal", case, TfmSettings(), t)
    runs = {}
    for source, amps in (("solver", mode.simulated), ("theory", mode.theory)):
        r1 = np.asarray(amps["solids_fraction"]) ** 2
        mass = np.stack([r1, 10.0 * np.ones_like(t), 20.0 * np.ones_like(t)], axis=1)
        momentum = np.stack([np.ones_like(t), np.ones_like(t), np.ones_like(t)], axis=1) * 1e5
        spectra = {name: (mass if name.startswith("R") else momentum)
                   for name in SPECTRUM_VARIABLES}
        attrs = {"method": "tfm", "phi": 0.3, "restitution": 0.8, "re_t0": 5.0,
                 "rho_star": 1000.0, "box_length": 24.0, "seed": 0, "replicate": 0,
                 "t_end": 10.0, "tfm.eps_m": 0.01, "tfm.k_form": "mfix_exa"}
        runs[source] = run_dataset(t, np.ones_like(t), spectra, dphi_max=np.full(t.size, 0.02),
                                   attrs=attrs)
    got = {k: assess([r], t_end=10.0, growth_window=8.0).replicates.iloc[0]
           for k, r in runs.items()}
    assert got["solver"]["growth_flag"] == "before_t_end"
    assert got["solver"]["R1_rate"] > 0
    assert got["solver"]["R1_rate"] == pytest.approx(got["theory"]["R1_rate"], rel=0.10)
    quasi_static = BACKENDS["tfm"].criterion.theory_rate(runs["solver"].attrs, 6.0)
    assert got["solver"]["R1_rate_theory"] == pytest.approx(quasi_static, rel=1e-12)
    assert got["solver"]["R1_rate"] == pytest.approx(quasi_static, rel=0.15)
