"""Exponential growth rates of the first modes of a run's spectra, with standard errors.

The rate of ``R1`` (the first mass mode, ``sum |rho_k|^2`` over the shell ``round(|n|) = 1``)
and of ``P1`` is the least-squares slope of ``ln R1`` (``ln P1``) against ``t*`` over a window,

    ln y_i = a + r t_i + e_i,   r = sum (t_i - <t>)(ln y_i - <ln y>) / sum (t_i - <t>)^2,
    se(r) = sqrt( sum e_i^2 / (n - 2) / sum (t_i - <t>)^2 ),

in ``1/t*`` (``sqrt(T0)/d``); a mode amplitude grows at half the rate of its spectrum. The
window starts at the run's first rise of ``P1/P2`` to the threshold (``t*_vv``: the clustering
that follows the velocity vortices) and lasts ``growth_window``, cut at the run's end; none
without a vortex onset (flag ``no_vortex_onset``). The KT-TFM, whose filtered initial field
starts with ``P1/P2`` far above 1, has no vortex onset: its criterion's window ends at
``t_end``, where its verdict is taken (``growth_anchor = "t_end"``; cut at the first output).
A criterion that carries a linear theory (``theory_rate``) gives that theory's rate of ``R1`` at
the window's middle beside the fit. At least 3 outputs must fall in the window (NaN
otherwise, with ``growth_flag`` saying why).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr
from scipy import stats

from hcsflow.criteria.options import CriteriaOptions

#: Values of ``growth_flag``.
GROWTH_FLAGS: tuple[str, ...] = ("after_t_vv", "before_t_end", "no_vortex_onset",
                                 "too_few_points")


@dataclass(frozen=True)
class GrowthFit:
    """``rate`` and its standard error ``stderr`` (``1/t*``) of ``ln y`` over ``[t_start,
    t_stop]`` from ``n_points`` outputs; the fit is ``ln y = intercept + rate t*``."""

    rate: float
    stderr: float
    n_points: int
    t_start: float
    t_stop: float
    intercept: float = math.nan


def fit_growth(t_star: np.ndarray, y: np.ndarray, t_start: float, t_stop: float) -> GrowthFit:
    """Least-squares exponential growth rate of ``y`` over the outputs with
    ``t_start <= t* <= t_stop`` (module doc). NaN rate (and error) with fewer than 3 positive,
    finite values there."""
    t = np.asarray(t_star, dtype=float)
    v = np.asarray(y, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        sel = (t >= t_start) & (t <= t_stop) & np.isfinite(v) & (v > 0.0)
    n = int(sel.sum())
    if n < 3:
        return GrowthFit(math.nan, math.nan, n, float(t_start), float(t_stop))
    ts, ly = t[sel], np.log(v[sel])
    dt = ts - ts.mean()
    sxx = float(np.sum(dt * dt))
    rate = float(np.sum(dt * (ly - ly.mean())) / sxx)
    resid = ly - ly.mean() - rate * dt
    stderr = float(math.sqrt(float(np.sum(resid * resid)) / (n - 2) / sxx))
    intercept = float(ly.mean() - rate * ts.mean())
    return GrowthFit(rate, stderr, n, float(ts[0]), float(ts[-1]), intercept)


#: A linear theory's growth rate of R1 for a run: ``(run attributes, t*) -> d ln R1/dt*``.
TheoryRate = Callable[[Mapping[str, Any], float], float]


#: Where a run's window starts: after its vortex onset, or ending at ``t_end``.
ANCHORS: tuple[str, ...] = ("t_vv", "t_end")


def run_growth(run: xr.Dataset, values: Mapping[str, Any], opt: CriteriaOptions,
               anchor: str = "t_vv", theory_rate: TheoryRate | None = None) -> dict[str, Any]:
    """The growth rates of ``R1`` and ``P1`` of one run (module doc), as table columns.

    ``values``: the run's :meth:`hcsflow.criteria.series.Series.evaluate` (its ``t_vv``);
    ``anchor``: ``t_vv`` (the window starts at the vortex onset) or ``t_end`` (it ends at
    ``t_end``: the criterion's own :attr:`growth_anchor`);
    columns ``R1_rate``, ``R1_rate_se``, ``P1_rate``, ``P1_rate_se``, ``growth_t_start``,
    ``growth_t_stop``, ``growth_points``, ``growth_flag``, ``R1_fit_intercept`` (``ln R1`` of
    the fit at ``t* = 0``) and ``R1_rate_theory`` (NaN without a theory)."""
    if anchor not in ANCHORS:
        raise ValueError(f"anchor = {anchor!r} is not one of {list(ANCHORS)}")
    t = np.asarray(run["t_star"].values, dtype=float)
    t_vv = float(values["t_vv"])
    if anchor == "t_end":
        stop = min(opt.t_end, float(t[-1]))
        start, flag = max(stop - opt.growth_window, float(t[0])), "before_t_end"
    elif np.isfinite(t_vv):
        start, stop, flag = t_vv, min(t_vv + opt.growth_window, float(t[-1])), "after_t_vv"
    else:
        start = stop = math.nan
        flag = "no_vortex_onset"
    out: dict[str, Any] = {"growth_t_start": start, "growth_t_stop": stop, "growth_points": 0,
                           "growth_flag": flag, "R1_rate_theory": math.nan}
    for name, variable in (("R1", opt.mass_variable), ("P1", opt.momentum_variable)):
        fit = fit_growth(t, run[variable].values[:, 0], start, stop)
        out[f"{name}_rate"], out[f"{name}_rate_se"] = fit.rate, fit.stderr
        if name == "R1":
            out["growth_points"] = fit.n_points
            out["R1_fit_intercept"] = fit.intercept
    if flag != "no_vortex_onset" and out["growth_points"] < 3:
        out["growth_flag"] = "too_few_points"
    if theory_rate is not None and np.isfinite(out["R1_rate"]):
        out["R1_rate_theory"] = float(theory_rate(run.attrs, 0.5 * (start + stop)))
    return out


def size_growth(rows: Sequence[Mapping[str, Any]], confidence: float) -> dict[str, Any]:
    """Per size: the replicate mean of each rate and its Student-t interval at ``confidence``
    (``mean -/+ t_{n-1} s/sqrt(n)`` over the replicates with a rate; with one replicate, its
    own fit's standard error), and the mean theory rate."""
    out: dict[str, Any] = {}
    q = 0.5 * (1.0 + confidence)
    for name in ("R1", "P1"):
        rates = np.array([r[f"{name}_rate"] for r in rows], dtype=float)
        errors = np.array([r[f"{name}_rate_se"] for r in rows], dtype=float)
        ok = np.isfinite(rates)
        n = int(ok.sum())
        mean = float(rates[ok].mean()) if n else math.nan
        if n >= 2:
            half = float(stats.t.ppf(q, n - 1) * rates[ok].std(ddof=1) / math.sqrt(n))
        elif n == 1:
            half = float(stats.norm.ppf(q) * errors[ok][0])
        else:
            half = math.nan
        out[f"{name}_rate"] = mean
        out[f"{name}_rate_lower"] = mean - half
        out[f"{name}_rate_upper"] = mean + half
        out[f"{name}_rate_replicates"] = n
    theory = np.array([r["R1_rate_theory"] for r in rows], dtype=float)
    out["R1_rate_theory"] = float(np.nanmean(theory)) if np.isfinite(theory).any() else math.nan
    return out
