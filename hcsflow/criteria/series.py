"""Time series of one run or of a replicate mean: onset times, ratios, ``dphi_max`` trends.

Onset times (paper, Fig. 3): the first time a mode ratio rises to the threshold, by linear
interpolation between the two output points that bracket the first upward crossing; the
initial state is never an onset (:func:`onset`). ``t*`` is in ``d/sqrt(T0)`` throughout.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr

from hcsflow.criteria.options import CriteriaOptions
from hcsflow.units import T_END_RTOL

#: Values of the onset flags ``t_vv_flag``, ``t_c_flag``, ``t_c23_flag``.
ONSET_FLAGS: tuple[str, ...] = ("crossed", "never", "starts_above", "counted_at_start")
#: Condition attributes: all runs of one assessment share them.
CONDITION_ATTRS: tuple[str, ...] = ("method", "phi", "restitution", "re_t0", "rho_star")


@dataclass(frozen=True)
class Onset:
    """First upward crossing of a threshold: ``time`` (``d/sqrt(T0)``, NaN if none) and ``flag``
    (one of :data:`ONSET_FLAGS`)."""

    time: float
    flag: str


def onset(t_star: np.ndarray, ratio: np.ndarray, threshold: float = 1.0, *,
          count_initial: bool = False) -> Onset:
    """The first time ``ratio(t*)`` rises to ``threshold``, by linear interpolation.

    With ``i >= 1`` the first output index where ``ratio[i] >= threshold > ratio[i-1]``: the
    crossing of the straight line through the two bracketing points,
    ``t*_{i-1} + (threshold - r_{i-1}) (t*_i - t*_{i-1}) / (r_i - r_{i-1})`` (``t*_i`` when
    ``r_{i-1}`` is not finite), flag ``crossed``. The first output is never an onset: a ratio
    that starts at or above the threshold has flag ``starts_above`` unless it falls below and
    rises again; one never reached, ``never``; both with time NaN. NaN ratios never count as
    reached. ``count_initial=True`` restores the earlier rule (an initial ratio at or above the
    threshold is an onset at ``t*[0]``, flag ``counted_at_start``).
    """
    t = np.asarray(t_star, dtype=float)
    r = np.asarray(ratio, dtype=float)
    if t.shape != r.shape or t.ndim != 1 or t.size == 0:
        raise ValueError(f"t_star and ratio must be 1-D of one shape, got {t.shape} and {r.shape}")
    with np.errstate(invalid="ignore"):
        reached = r >= threshold
    if reached[0] and count_initial:
        return Onset(float(t[0]), "counted_at_start")
    rising = np.nonzero(reached[1:] & ~reached[:-1])[0]
    if rising.size == 0:
        return Onset(math.nan, "starts_above" if reached[0] else "never")
    i = int(rising[0]) + 1
    r0, r1 = r[i - 1], r[i]
    t0, t1 = t[i - 1], t[i]
    if r1 == threshold or not np.isfinite(r0):
        return Onset(float(t1), "crossed")
    t_cross = t0 + (threshold - r0) * (t1 - t0) / (r1 - r0)
    return Onset(float(min(max(t_cross, t0), t1)), "crossed")


def first_crossing(t_star: np.ndarray, ratio: np.ndarray, threshold: float = 1.0, *,
                   count_initial: bool = False) -> float:
    """:func:`onset`'s time alone (NaN where there is no onset)."""
    return onset(t_star, ratio, threshold, count_initial=count_initial).time


def value_at(t_star: np.ndarray, y: np.ndarray, t: float) -> float:
    """``y`` at time ``t`` by linear interpolation between output points (``t`` in the series)."""
    return float(np.interp(t, np.asarray(t_star, dtype=float), np.asarray(y, dtype=float)))


def max_until(t_star: np.ndarray, y: np.ndarray, t_end: float) -> float:
    """Largest value of ``y`` over ``t* <= t_end``, the interpolated value at ``t_end`` included."""
    t = np.asarray(t_star, dtype=float)
    v = np.asarray(y, dtype=float)
    upto = v[t <= t_end]
    candidates = [value_at(t, v, t_end), *upto.tolist()]
    finite = [c for c in candidates if np.isfinite(c)]
    return max(finite) if finite else math.nan


def tail_slope(t_star: np.ndarray, y: np.ndarray, t_end: float, window: float) -> float:
    """Least-squares slope ``dy/dt*`` of the output points with ``t_end - window <= t* <= t_end``.

    ``slope = sum (t - <t>)(y - <y>) / sum (t - <t>)^2`` over those points (units: units of ``y``
    per ``d/sqrt(T0)``). Raises ValueError naming ``slope_window`` when fewer than 2 points fall
    in the window.
    """
    t = np.asarray(t_star, dtype=float)
    v = np.asarray(y, dtype=float)
    eps = T_END_RTOL * max(abs(t_end), 1.0)
    sel = (t >= t_end - window - eps) & (t <= t_end + eps)
    if int(sel.sum()) < 2:
        spacing = float(np.median(np.diff(t))) if t.size > 1 else math.nan
        raise ValueError(
            f"slope_window = {window:g} holds {int(sel.sum())} output point(s) before t_end = "
            f"{t_end:g} (output spacing about {spacing:g}); it must hold at least 2: widen it"
        )
    ts, vs = t[sel], v[sel]
    dt = ts - ts.mean()
    return float(np.sum(dt * (vs - vs.mean())) / np.sum(dt * dt))


def dphi_criterion_over_time(t_star: np.ndarray, dphi: np.ndarray, at: np.ndarray,
                             threshold: float, window: float, *,
                             full_window: bool = False) -> np.ndarray:
    """The KT-TFM criterion judged at every time of ``at``: ``dphi_max(t) > threshold`` and the
    least-squares slope of the output points in ``[t - window, t]`` (:func:`tail_slope`) > 0.

    Exactly what the criterion reads with ``t_end = t`` (:class:`hcsflow.criteria.rules.
    DphiCriterion`); where the window holds fewer than 2 points (the first output) it reads
    False, so the initial state is never an onset. ``full_window``: also False where the window
    reaches before the first output (``t - window < t*_0``). Returns a bool array like ``at``.
    """
    t = np.asarray(t_star, dtype=float)
    d = np.asarray(dphi, dtype=float)
    out = np.zeros(np.shape(at), dtype=bool)
    eps = T_END_RTOL * max(abs(float(t[-1])), 1.0)
    for i, when in enumerate(np.asarray(at, dtype=float)):
        if full_window and when - window < t[0] - eps:
            continue
        if not value_at(t, d, when) > threshold:
            continue
        try:
            out[i] = tail_slope(t, d, when, window) > 0.0
        except ValueError:
            out[i] = False
    return out


def dphi_onset(t_star: np.ndarray, dphi: np.ndarray, threshold: float, window: float) -> Onset:
    """The KT-TFM onset: the first output time, a whole ``window`` after the first output, at
    which :func:`dphi_criterion_over_time` reads unstable, i.e. ``dphi_max`` above
    ``threshold`` and rising over ``window`` (flag ``crossed``; NaN with ``never`` if it never
    does). The time is that output's, not interpolated: the slope is known only at output
    points. The whole window keeps out the first outputs, where the field filtered from the
    particles rises for a moment before it decays (measured: at L* 12 and 16, phi 0.3,
    ``dphi_max`` 0.12-0.13 at t* 0, a little higher at t* 0.5, a minimum near t* 13)."""
    t = np.asarray(t_star, dtype=float)
    hits = np.nonzero(dphi_criterion_over_time(t, dphi, t, threshold, window,
                                               full_window=True))[0]
    if hits.size == 0:
        return Onset(math.nan, "never")
    return Onset(float(t[hits[0]]), "crossed")


def _mode_ratio(values: np.ndarray, lo: int, hi: int) -> np.ndarray:
    """``values[:, lo-1] / values[:, hi-1]`` (modes counted from 1); NaN if too few modes."""
    if values.shape[1] < hi:
        return np.full(values.shape[0], math.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        return values[:, lo - 1] / values[:, hi - 1]


def key_float(value: Any) -> float:
    return float(round(float(value), 12))


def condition_key(run: xr.Dataset) -> tuple[str, float, float, float, float]:
    """``(method, phi, restitution, re_t0, rho_star)`` of a run (floats rounded to 12 decimals)."""
    missing = [k for k in CONDITION_ATTRS if k not in run.attrs]
    if missing:
        raise ValueError(f"run has no attribute(s) {missing}: not a run-output contract dataset")
    a = run.attrs
    return (
        str(a["method"]),
        key_float(a["phi"]),
        key_float(a["restitution"]),
        key_float(a["re_t0"]),
        key_float(a["rho_star"]),
    )


def group_by_condition(
    runs: Sequence[xr.Dataset],
) -> dict[tuple[str, float, float, float, float], list[xr.Dataset]]:
    """Runs grouped by :func:`condition_key`, groups in sorted key order."""
    return _grouped(runs, condition_key)


def runs_by_size(runs: Sequence[xr.Dataset]) -> dict[float, list[xr.Dataset]]:
    """Runs grouped by their ``box_length`` attribute (L*, in particle diameters), sizes in
    ascending order, runs in their given order within a size."""
    return _grouped(runs, lambda run: key_float(run.attrs["box_length"]))


def _grouped(runs: Sequence[xr.Dataset], key: Callable[[xr.Dataset], Any]
             ) -> dict[Any, list[xr.Dataset]]:
    """Runs grouped by ``key(run)``, groups in sorted key order, runs in their given order."""
    groups: dict[Any, list[xr.Dataset]] = {}
    for run in runs:
        groups.setdefault(key(run), []).append(run)
    return dict(sorted(groups.items()))


def mass_modes_at(series: Sequence[Series], t: float | np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Each replicate's ``R1`` and ``R2`` (modes 1 and 2 of its mass spectrum, dimensionless) at
    ``t`` (t*, linear in time between outputs): two arrays of shape (n_replicates,) for a
    scalar ``t``, (n_replicates, n_t) for an array."""
    return (np.array([np.interp(t, s.t, s.mass[:, 0]) for s in series]),
            np.array([np.interp(t, s.t, s.mass[:, 1]) for s in series]))


def _common_grid(runs: Sequence[xr.Dataset]) -> np.ndarray:
    """The runs' shared output times, or the union of their times over the common time span."""
    grids = [np.asarray(r["t_star"].values, dtype=float) for r in runs]
    first = grids[0]
    if all(g.shape == first.shape and np.array_equal(g, first) for g in grids[1:]):
        return first
    start = max(g[0] for g in grids)
    stop = min(g[-1] for g in grids)
    union = np.unique(np.concatenate(grids))
    return union[(union >= start) & (union <= stop)]


def _on_grid(run: xr.Dataset, name: str, grid: np.ndarray, n_modes: int | None) -> np.ndarray:
    """Run variable interpolated linearly onto ``grid``: (n_t,) or (n_t, n_modes)."""
    t = np.asarray(run["t_star"].values, dtype=float)
    values = np.asarray(run[name].values, dtype=float)
    if n_modes is None:
        return np.interp(grid, t, values)
    return np.stack([np.interp(grid, t, values[:, m]) for m in range(n_modes)], axis=1)


@dataclass
class Series:
    """Ratios of one series (one replicate, or the replicate mean) on its time grid."""

    t: np.ndarray
    mass: np.ndarray  # (n_t, <=3) modes 1..3 of the mass spectrum
    momentum: np.ndarray  # (n_t, 2) modes 1..2 of the momentum spectrum
    dphi: np.ndarray | None

    def ratios(self) -> dict[str, np.ndarray]:
        """``P1/P2`` (``vv``), ``R1/R2`` (``c``) and ``R2/R3`` (``c23``) at every output."""
        return {
            "vv": _mode_ratio(self.momentum, 1, 2),
            "c": _mode_ratio(self.mass, 1, 2),
            "c23": _mode_ratio(self.mass, 2, 3),
        }

    def evaluate(self, opt: CriteriaOptions, *, strict_slope: bool) -> dict[str, Any]:
        """Onset times and flags, the ratios at the first output and at ``t_end``, the largest
        ``R1/R2`` up to ``t_end``, ``dphi_max``'s value and slope at ``t_end``, its onset
        ``t_dphi`` (:func:`dphi_onset`; NaN, flag ``never``, without ``dphi_max``) and the last
        output time ``t_last`` (where a replicate without onset is censored).

        ``strict_slope``: raise when the slope window is too narrow (the TFM criterion needs the
        slope); otherwise the slope is NaN then (information only).
        """
        t_end, thr = opt.t_end, opt.ratio_threshold
        ratios = self.ratios()
        out: dict[str, Any] = {"t_last": float(self.t[-1])}
        for key, ratio in ratios.items():
            found = onset(self.t, ratio, thr, count_initial=opt.count_initial)
            out[f"t_{key}"] = found.time
            out[f"t_{key}_flag"] = found.flag
        for key, label in (("c", "R1R2"), ("vv", "P1P2"), ("c23", "R2R3")):
            out[f"{label}_t0"] = float(ratios[key][0])
            out[f"{label}_t_end"] = value_at(self.t, ratios[key], t_end)
        out["ratio_c_max"] = max_until(self.t, ratios["c"], t_end)
        out["dphi_max_at_t_end"] = math.nan
        out["dphi_max_slope"] = math.nan
        out["t_dphi"], out["t_dphi_flag"] = math.nan, "never"
        if self.dphi is not None:
            found = dphi_onset(self.t, self.dphi, opt.dphi_threshold, opt.slope_window)
            out["t_dphi"], out["t_dphi_flag"] = found.time, found.flag
            out["dphi_max_at_t_end"] = value_at(self.t, self.dphi, t_end)
            try:
                out["dphi_max_slope"] = tail_slope(self.t, self.dphi, t_end, opt.slope_window)
            except ValueError:
                if strict_slope:
                    raise
        return out


def replicate_series(run: xr.Dataset, opt: CriteriaOptions) -> Series:
    mass = np.asarray(run[opt.mass_variable].values, dtype=float)[:, :3]
    momentum = np.asarray(run[opt.momentum_variable].values, dtype=float)[:, :2]
    dphi = np.asarray(run["dphi_max"].values, dtype=float) if "dphi_max" in run else None
    return Series(np.asarray(run["t_star"].values, dtype=float), mass, momentum, dphi)


def mean_series(runs: Sequence[xr.Dataset], opt: CriteriaOptions) -> Series:
    """Replicate-mean spectra (and ``dphi_max``) on the common grid: ``mean_k R_m^(k)(t)``."""
    grid = _common_grid(runs)
    n_mass = min(3, runs[0].sizes["mode"])
    mass = np.mean([_on_grid(r, opt.mass_variable, grid, n_mass) for r in runs], axis=0)
    momentum = np.mean([_on_grid(r, opt.momentum_variable, grid, 2) for r in runs], axis=0)
    dphi = None
    if all("dphi_max" in r for r in runs):
        dphi = np.mean([_on_grid(r, "dphi_max", grid, None) for r in runs], axis=0)
    return Series(grid, mass, momentum, dphi)


def earliest(values: list[float]) -> float:
    finite = [v for v in values if np.isfinite(v)]
    return min(finite) if finite else math.nan


def largest(values: list[float]) -> float:
    finite = [v for v in values if np.isfinite(v)]
    return max(finite) if finite else math.nan
