"""Kaplan-Meier fraction clustered, the fraction rule's L*_c and its bootstrap interval
(hcsflow.criteria.survival) against printed and hand-worked values and known distributions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hcsflow.criteria.survival import (
    ALL_STABLE,
    ALL_UNSTABLE,
    BRACKETED,
    Onsets,
    crossing_size,
    fraction_at,
    fraction_critical_size,
    kaplan_meier,
    resampled_fractions,
)


def test_kaplan_meier_of_the_textbook_example() -> None:
    """The 6-MP arm of Freireich et al.'s leukaemia trial (Gehan 1965), the textbook example of
    Kaplan-Meier (Kleinbaum & Klein, Survival Analysis, 3rd ed., ch. 2; R's
    ``survfit(Surv(time, cens) ~ 1)`` on ``gehan``): remission times in weeks, + censored.
    Printed survival (3 decimals) and Greenwood standard errors (4 decimals) at each event time."""
    events = [6, 6, 6, 7, 10, 13, 16, 22, 23]
    censored = [6, 9, 10, 11, 17, 19, 20, 25, 32, 32, 34, 35]
    onsets = Onsets(np.array(events + [np.nan] * len(censored), dtype=float),
                    np.array([40.0] * len(events) + censored, dtype=float))
    km = kaplan_meier(onsets).set_index("t_star")
    printed = {6: (21, 3, 0.857, 0.0764), 7: (17, 1, 0.807, 0.0869), 10: (15, 1, 0.753, 0.0963),
               13: (12, 1, 0.690, 0.1068), 16: (11, 1, 0.627, 0.1141),
               22: (7, 1, 0.538, 0.1282), 23: (6, 1, 0.448, 0.1346)}
    for t, (n_risk, n_event, survival, se) in printed.items():
        row = km.loc[float(t)]
        assert (row["at_risk"], row["events"]) == (n_risk, n_event)
        assert 1.0 - row["fraction"] == pytest.approx(survival, abs=5e-4)
        assert row["fraction_se"] == pytest.approx(se, abs=5e-5)
    assert km.loc[0.0, "fraction"] == 0.0
    assert km["censored"].sum() == len(censored)


def test_fraction_at_a_hand_worked_set_with_censoring() -> None:
    """Five replicates: onsets at t* 100 and 150, one run ending at t* 120 without one, two
    without an onset by t* 300. By hand: S = 1 - 1/5 = 0.8 from t* 100; at t* 150 three are at
    risk (the one censored at 120 is not), S = 0.8 (1 - 1/3) = 0.5333."""
    onsets = Onsets(np.array([100.0, 150.0, np.nan, np.nan, np.nan]),
                    np.array([300.0, 300.0, 300.0, 120.0, 300.0]))
    got = fraction_at(onsets, [0.0, 99.9, 100.0, 149.0, 150.0, 300.0])
    np.testing.assert_allclose(got, [0.0, 0.0, 0.2, 0.2, 1.0 - 0.8 * 2.0 / 3.0,
                                     1.0 - 0.8 * 2.0 / 3.0], rtol=0, atol=1e-15)
    # without censoring before t* it is the plain fraction
    plain = Onsets(np.array([100.0, 150.0, np.nan, 250.0]), np.full(4, 300.0))
    np.testing.assert_allclose(fraction_at(plain, [120.0, 200.0, 300.0]), [0.25, 0.5, 0.75])
    # an onset after the run's end is not observed
    late = Onsets(np.array([400.0]), np.array([300.0]))
    assert not late.observed[0] and fraction_at(late, [500.0])[0] == 0.0


def test_resampled_fractions_count_like_kaplan_meier() -> None:
    """The counted path (every run past the times) and Kaplan-Meier per resample agree."""
    onsets = Onsets(np.array([10.0, 20.0, np.nan, 30.0, np.nan, 15.0]), np.full(6, 50.0))
    at = np.array([0.0, 12.0, 20.0, 25.0, 49.0])
    fast = resampled_fractions(onsets, at, 200, np.random.default_rng(4))
    picks = np.random.default_rng(4).integers(0, 6, size=(200, 6))
    slow = np.stack([fraction_at(Onsets(onsets.time[p], onsets.end[p]), at) for p in picks])
    np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-15)


def test_crossing_size_by_hand() -> None:
    sizes = [10.0, 20.0, 30.0, 40.0]
    value, code, non_monotone = crossing_size(sizes, [[0.0, 0.2, 0.6, 0.8],
                                                      [0.0, 0.0, 0.0, 0.4],
                                                      [0.5, 0.6, 1.0, 1.0],
                                                      [0.0, 0.8, 0.4, 1.0]], 0.5)
    assert value[0] == pytest.approx(20.0 + 0.3 / 0.4 * 10.0, rel=1e-14)
    assert code.tolist() == [BRACKETED, ALL_STABLE, ALL_UNSTABLE, BRACKETED]
    assert value[1] == math.inf and value[2] == -math.inf
    assert value[3] == pytest.approx(10.0 + 0.5 / 0.8 * 10.0, rel=1e-14)
    assert non_monotone.tolist() == [False, False, False, True]
    with pytest.raises(ValueError, match="increasing"):
        crossing_size([20.0, 10.0], [0.1, 0.9], 0.5)


LC_TRUE, EXPONENT, T_OBS, T_END = 25.0, 3.0, 200.0, 300.0
SIZES = np.array([12.0, 18.0, 24.0, 30.0, 36.0])


def _synthetic(n: int, seed: int) -> list[Onsets]:
    """Onset times exponential with rate ln2/T_OBS (L*/25)^3, so that exactly half the
    replicates of L* = 25 have clustered by t* = 200: the true L*_c(200) = 25."""
    rng = np.random.default_rng(seed)
    out = []
    for size in SIZES:
        rate = math.log(2.0) / T_OBS * (size / LC_TRUE) ** EXPONENT
        t = rng.exponential(1.0 / rate, n)
        out.append(Onsets(np.where(t <= T_END, t, np.nan), np.full(n, T_END)))
    return out


@pytest.mark.parametrize("n_replicates", [5, 10])
def test_bootstrap_interval_covers_the_true_size_at_its_level(n_replicates: int) -> None:
    """Over 400 independent replicate sets the 90% interval covers the true L*_c = 25 in
    0.85-0.95 of them (binomial standard error 0.015 at 0.9; measured: 0.907 with 5
    replicates, 0.900 with 10, 300 sets each)."""
    hits, widths = 0, []
    for seed in range(400):
        found = fraction_critical_size(SIZES, _synthetic(n_replicates, seed), [T_OBS],
                                       confidence=0.9, samples=500, seed=seed)
        lo = -math.inf if math.isnan(found.lower[0]) else found.lower[0]
        hi = math.inf if math.isnan(found.upper[0]) else found.upper[0]
        hits += lo <= LC_TRUE <= hi
        widths.append(hi - lo)
    assert 0.85 <= hits / 400 <= 0.95
    assert np.median(widths) < (14.0 if n_replicates == 5 else 10.0)


def test_fraction_rule_does_not_drift_with_the_replicate_count() -> None:
    """The replicate-count effect of the paper's DNS rule: with more replicates "any replicate
    clustered" can only call more sizes unstable, so its L*_c falls; the fraction rule's estimate
    stays at the true 25 (mean over 200 sets within 1.5 for 5 and for 20 replicates)."""
    means = {}
    any_rule = {}
    for n in (5, 20):
        values, smallest_any = [], []
        for seed in range(200):
            sets = _synthetic(n, 10_000 + seed)
            found = fraction_critical_size(SIZES, sets, [T_OBS], samples=10, seed=seed)
            if np.isfinite(found.value[0]):
                values.append(found.value[0])
            unstable = [bool(np.any(s.time <= T_OBS)) for s in sets]
            smallest_any.append(SIZES[unstable.index(True)] if any(unstable) else np.nan)
        means[n] = float(np.mean(values))
        any_rule[n] = float(np.nanmean(smallest_any))
    assert means[5] == pytest.approx(LC_TRUE, abs=1.5)
    assert means[20] == pytest.approx(LC_TRUE, abs=1.5)
    assert any_rule[20] < any_rule[5] - 3.0
