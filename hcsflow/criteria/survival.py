"""Onset-time distributions: the fraction of replicates clustered by ``t*`` and ``L*_c(t*)``.

Every replicate of a size has an onset time of the method's criterion (``t*_c`` from ``R1/R2``;
for the KT-TFM ``t*_dphi``, :func:`hcsflow.criteria.series.dphi_onset`) or none by the end of
its run, where it is *censored* (kept, not dropped). The fraction clustered by ``t*`` is the
Kaplan-Meier estimate (Kaplan & Meier 1958)

    F(t*) = 1 - S(t*),   S(t*) = prod_{t_i <= t*} (1 - d_i/n_i),

over the distinct onset times ``t_i`` with ``d_i`` onsets at ``t_i`` and ``n_i`` replicates still
at risk (neither clustered nor censored before ``t_i``; one censored at ``t_i`` is at risk
there), with Greenwood's variance ``S^2 sum d_i/(n_i (n_i - d_i))``. Where every replicate runs
past ``t*`` this is the plain fraction ``#{onset <= t*}/n``.

The fraction rule (``replicate_rule: fraction``): a size is unstable by ``t*`` when
``F(L*, t*) >= fraction_threshold`` (0.5), and ``L*_c(t*)`` is where ``F`` crosses the
threshold, linear in ``L*`` between the largest size below it and the smallest size at or
above it (:func:`crossing_size`). Its interval is a percentile bootstrap over replicates,
stratified by size (each size's replicates resampled with replacement, ``bootstrap_samples``
times, from ``bootstrap_seed``), at level ``confidence``. Unlike "any replicate" (which can only
call more sizes unstable as replicates are added) and the ratio of replicate means (which mixes
clustered and unclustered replicates), ``F`` estimates one number per size whatever the
replicate count; more replicates narrow the interval.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

#: Codes of :func:`crossing_size`: bracketed; every size below the threshold; the smallest
#: size already at or above it.
BRACKETED, ALL_STABLE, ALL_UNSTABLE = 0, 1, 2


@dataclass(frozen=True)
class Onsets:
    """Onset times of the replicates of one size: ``time`` (``d/sqrt(T0)``; NaN where none),
    ``end`` (the run's last output: where a replicate without onset is censored)."""

    time: NDArray[np.float64]
    end: NDArray[np.float64]

    def __post_init__(self) -> None:
        time = np.asarray(self.time, dtype=float)
        end = np.asarray(self.end, dtype=float)
        if time.ndim != 1 or time.shape != end.shape or time.size == 0:
            raise ValueError(f"onset times and ends must be non-empty 1-D of one shape, got "
                             f"{time.shape} and {end.shape}")
        if not np.all(np.isfinite(end)):
            raise ValueError("every replicate needs a finite end time")
        object.__setattr__(self, "time", time)
        object.__setattr__(self, "end", end)

    @property
    def observed(self) -> NDArray[np.bool_]:
        """Whether each replicate's onset falls within its run."""
        return np.isfinite(self.time) & (self.time <= self.end)

    @property
    def duration(self) -> NDArray[np.float64]:
        """The onset time where observed, else the censoring time."""
        return np.where(self.observed, self.time, self.end)


def kaplan_meier(onsets: Onsets, start: float = 0.0) -> pd.DataFrame:
    """The Kaplan-Meier curve of the fraction clustered (module doc), one row per distinct
    onset or censoring time after a first row at ``start`` (``F = 0``).

    Columns: ``t_star``, ``at_risk`` (``n_i``), ``events`` (``d_i``), ``censored`` (replicates
    censored at that time), ``fraction`` (``F = 1 - S`` just after ``t_star``; a step function,
    constant until the next row) and ``fraction_se`` (Greenwood; NaN once ``S = 0``).
    """
    dur, obs = onsets.duration, onsets.observed
    times = np.unique(dur)
    rows = [{"t_star": float(start), "at_risk": int(dur.size), "events": 0, "censored": 0,
             "fraction": 0.0, "fraction_se": 0.0}]
    survival, greenwood = 1.0, 0.0
    for t in times:
        at_risk = int(np.sum(dur >= t))
        events = int(np.sum(obs & (dur == t)))
        censored = int(np.sum(~obs & (dur == t)))
        if events:
            survival *= 1.0 - events / at_risk
            greenwood = (greenwood + events / (at_risk * (at_risk - events))
                         if at_risk > events else math.inf)
        se = survival * math.sqrt(greenwood) if math.isfinite(greenwood) else math.nan
        row = {"t_star": float(t), "at_risk": at_risk, "events": events,
               "censored": censored, "fraction": 1.0 - survival, "fraction_se": se}
        if t == start:
            rows[0] = row
        else:
            rows.append(row)
    return pd.DataFrame(rows)


def fraction_at(onsets: Onsets, at: ArrayLike) -> NDArray[np.float64]:
    """``F(t*)`` of :func:`kaplan_meier` at every time of ``at`` (right-continuous: an onset at
    ``t*`` counts at ``t*``)."""
    at = np.asarray(at, dtype=float)
    dur, obs = onsets.duration, onsets.observed
    survival = np.ones(at.shape)
    for t in np.unique(dur[obs]):
        at_risk = np.sum(dur >= t)
        events = np.sum(obs & (dur == t))
        survival = np.where(at >= t, survival * (1.0 - events / at_risk), survival)
    return 1.0 - survival


def resampled_fractions(onsets: Onsets, at: ArrayLike, samples: int,
                        rng: np.random.Generator) -> NDArray[np.float64]:
    """``F(t*)`` at ``at`` for ``samples`` bootstrap resamples of the replicates (drawn with
    replacement): shape ``(samples, len(at))``.

    Where every replicate runs to ``max(at)`` or beyond, Kaplan-Meier is the plain fraction and
    all resamples are counted at once; otherwise each resample gets :func:`fraction_at`.
    """
    at = np.asarray(at, dtype=float)
    n = onsets.time.size
    picks = rng.integers(0, n, size=(samples, n))
    if at.size == 0:
        return np.zeros((samples, 0))
    if np.all(onsets.end >= at.max()):
        onset = np.where(onsets.observed, onsets.time, np.inf)[picks]  # (samples, n)
        counts = np.zeros((samples, at.size))
        for j in range(n):
            counts += onset[:, j, None] <= at[None, :]
        return counts / n
    return np.stack([fraction_at(Onsets(onsets.time[p], onsets.end[p]), at) for p in picks])


def crossing_size(sizes: ArrayLike, fraction: ArrayLike, threshold: float
                  ) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.bool_]]:
    """Where ``F`` crosses ``threshold`` along the sizes, for every leading index of ``fraction``.

    ``sizes`` ``(n_s,)`` increasing, ``fraction`` ``(..., n_s)``. With ``u`` the smallest size
    with ``F >= threshold`` and ``s`` the size before it, ``L*_c = L_s + (threshold - F_s)
    (L_u - L_s)/(F_u - F_s)``. Returns ``(L_c, code, non_monotone)``: ``code`` is
    :data:`BRACKETED`, :data:`ALL_STABLE` (``L_c = +inf``) or :data:`ALL_UNSTABLE` (the smallest
    size already at or above it: ``L_c = -inf``); ``non_monotone`` marks a size above ``u``
    below the threshold again (the value is still from the first crossing).
    """
    s = np.asarray(sizes, dtype=float)
    f = np.asarray(fraction, dtype=float)
    if s.ndim != 1 or f.shape[-1:] != s.shape or s.size == 0:
        raise ValueError(f"sizes (n,) and fraction (..., n) must agree, got {s.shape} and "
                         f"{f.shape}")
    if np.any(np.diff(s) <= 0.0):
        raise ValueError("sizes must be strictly increasing")
    unstable = f >= threshold
    has = unstable.any(axis=-1)
    u = np.argmax(unstable, axis=-1)
    code = np.where(~has, ALL_STABLE, np.where(u == 0, ALL_UNSTABLE, BRACKETED))
    lo = np.clip(u - 1, 0, s.size - 1)
    f_lo = np.take_along_axis(f, lo[..., None], axis=-1)[..., 0]
    f_hi = np.take_along_axis(f, u[..., None], axis=-1)[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        value = s[lo] + (threshold - f_lo) * (s[u] - s[lo]) / (f_hi - f_lo)
    value = np.where(code == ALL_STABLE, np.inf, np.where(code == ALL_UNSTABLE, -np.inf, value))
    index = np.arange(s.size)
    non_monotone = (has & np.any(~unstable & (index > u[..., None]), axis=-1))
    return value, code.astype(np.int64), non_monotone


@dataclass(frozen=True)
class FractionCriticalSize:
    """``L*_c`` of the fraction rule at the times ``t_star``: the estimate ``value`` (NaN
    where not bracketed), its bootstrap interval ``lower``, ``upper`` (NaN where the interval
    is open: a bound beyond the sizes run), ``code`` and ``non_monotone``
    (:func:`crossing_size`), and the fractions ``F`` (sizes x times)."""

    t_star: NDArray[np.float64]
    sizes: NDArray[np.float64]
    fraction: NDArray[np.float64]
    value: NDArray[np.float64]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    code: NDArray[np.int64]
    non_monotone: NDArray[np.bool_]


def fraction_critical_size(sizes: Sequence[float], onsets: Sequence[Onsets], at: ArrayLike,
                           threshold: float = 0.5, confidence: float = 0.9,
                           samples: int = 1000, seed: int = 0) -> FractionCriticalSize:
    """The fraction rule's ``L*_c`` at every time of ``at``, with its percentile bootstrap
    interval (module doc). ``sizes`` increasing; ``onsets[i]`` the replicates of ``sizes[i]``.

    Bounds of the interval: the ``(1 - confidence)/2`` and ``(1 + confidence)/2`` quantiles of
    the resampled ``L*_c`` (order statistics, ``inverted_cdf``), where a resample with no
    crossing counts as ``+inf`` (all sizes stable) or ``-inf`` (all unstable); an infinite bound
    is reported as NaN (open)."""
    s = np.asarray(sizes, dtype=float)
    at = np.asarray(at, dtype=float)
    if len(onsets) != s.size:
        raise ValueError(f"{len(onsets)} onset sets for {s.size} sizes")
    frac = np.stack([fraction_at(o, at) for o in onsets])  # (n_s, n_t)
    value, code, non_monotone = crossing_size(s, frac.T, threshold)
    rng = np.random.default_rng(seed)
    boot = np.stack([resampled_fractions(o, at, samples, rng) for o in onsets], axis=-1)
    boot_value, _, _ = crossing_size(s, boot, threshold)  # (samples, n_t)
    alpha = 0.5 * (1.0 - confidence)
    lower = np.quantile(boot_value, alpha, axis=0, method="inverted_cdf")
    upper = np.quantile(boot_value, 1.0 - alpha, axis=0, method="inverted_cdf")
    finite = np.isfinite(value)
    return FractionCriticalSize(
        t_star=at, sizes=s, fraction=frac,
        value=np.where(finite, value, np.nan),
        lower=np.where(np.isfinite(lower), lower, np.nan),
        upper=np.where(np.isfinite(upper), upper, np.nan),
        code=code, non_monotone=non_monotone,
    )


def _fmt(sizes: Sequence[float]) -> str:
    return " ".join(f"{s:g}" for s in sizes)


def fraction_summary(found: FractionCriticalSize, index: int, threshold: float = 0.5,
                     confidence: float = 0.9) -> dict[str, Any]:
    """The columns of a critical-size table (as :func:`hcsflow.criteria.critical_size`) for
    time ``found.t_star[index]``: ``L_c`` (interpolated), ``L_c_lower`` and ``L_c_upper`` (the
    bootstrap interval; for ``all_stable`` the largest size as a lower bound, for
    ``all_unstable`` the smallest as an upper bound), ``error`` (NaN), ``status``, ``message``
    and the stable, unstable and non-monotone sizes."""
    sizes = found.sizes
    frac = found.fraction[:, index]
    unstable = frac >= threshold
    code = int(found.code[index])
    out: dict[str, Any] = {
        "L_c": math.nan, "L_c_lower": math.nan, "L_c_upper": math.nan, "error": math.nan,
        "stable_sizes": _fmt(sizes[~unstable]), "unstable_sizes": _fmt(sizes[unstable]),
        "non_monotone_sizes": "",
    }
    shown = ", ".join(f"{s:g}: {f:.2f}" for s, f in zip(sizes, frac, strict=True))
    if code == ALL_STABLE:
        out.update(status="all_stable", L_c_lower=float(sizes[-1]),
                   message=f"F < {threshold:g} at every size (F = {shown}): L*_c > "
                           f"{sizes[-1]:g}, lower bound only")
        return out
    if code == ALL_UNSTABLE:
        out.update(status="all_unstable", L_c_upper=float(sizes[0]),
                   message=f"F >= {threshold:g} already at the smallest size (F = {shown}): "
                           f"L*_c <= {sizes[0]:g}, upper bound only")
        return out
    first = int(np.argmax(unstable))
    above = sizes[(~unstable) & (np.arange(sizes.size) > first)]
    status = "non_monotone" if found.non_monotone[index] else "bracketed"
    lo, hi = float(found.lower[index]), float(found.upper[index])
    interval = (f"{confidence:.0%} bootstrap interval [{'open' if math.isnan(lo) else f'{lo:.3g}'}"
                f", {'open' if math.isnan(hi) else f'{hi:.3g}'}]")
    prefix = ""
    if above.size:
        out["non_monotone_sizes"] = _fmt(above)
        prefix = (f"non-monotone: F below {threshold:g} again at {_fmt(above)}; first "
                  "crossing: ")
    out.update(status=status, L_c=float(found.value[index]), L_c_lower=lo, L_c_upper=hi,
               message=prefix + f"L*_c = {found.value[index]:.3g} where F crosses "
                       f"{threshold:g} between L* {sizes[first - 1]:g} and {sizes[first]:g} "
                       f"({interval}; F = {shown})")
    return out
