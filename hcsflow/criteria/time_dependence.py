"""``L*_c(t*)``: the critical size against the time at which the runs are judged, and the
onset-time distributions behind it.

The paper judges every size at one time (``t* = 200``) and finds that ``L*_c`` depends on that
choice. :func:`critical_size_time` judges the runs of a condition at every output time ``t*``
from the first to ``t_end``, each exactly as :func:`hcsflow.criteria.verdicts` would with
``t_end = t*`` (the configured rule, any of ``any``, ``mean``, ``fraction``), and returns
``L*_c(t*)`` with its bounds (paper rules) or its bootstrap interval (fraction rule). The table
is a step function: a row is written where a value changes, and holds until the next row (the
last row is at ``t_end``).

:func:`onset_tables` gives, for every run, the onset times of clustering (``t_c``), of the
velocity vortex (``t_vv``) and, where the runs hold ``dphi_max``, of the KT-TFM criterion
(``t_dphi``), with the replicates that have none kept as censored at their run's end; and per
size the Kaplan-Meier fraction that has had each onset by ``t*``
(:mod:`hcsflow.criteria.survival`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd
import xarray as xr

from hcsflow.backends import BACKENDS
from hcsflow.criteria.critical_size import critical_size
from hcsflow.criteria.options import OPTION_COLUMNS, CriteriaOptions, options_record
from hcsflow.criteria.series import (
    CONDITION_ATTRS,
    group_by_condition,
    mean_series,
    replicate_series,
)
from hcsflow.criteria.survival import Onsets, fraction_critical_size, fraction_summary, kaplan_meier
from hcsflow.criteria.verdicts import check_runs, runs_by_size

#: Columns of an ``L*_c(t*)`` table, after the condition and before the options.
TIME_COLUMNS: tuple[str, ...] = ("t_star", "critical_size", "lower", "upper", "status",
                                 "interval")
#: The onsets of the onset tables: key of :meth:`Series.evaluate` -> what it is.
ONSET_EVENTS: dict[str, str] = {
    "t_c": "clustering: first rise of R1/R2 to the threshold",
    "t_vv": "velocity vortex: first rise of P1/P2 to the threshold",
    "t_c23": "first rise of R2/R3 to the threshold",
    "t_dphi": "KT-TFM criterion: first output with dphi_max above its threshold and rising",
}


def _grid(runs: Sequence[xr.Dataset], t_end: float) -> np.ndarray:
    """Every output time of the runs from the latest first output to ``t_end``, and ``t_end``."""
    start = max(float(r["t_star"].values[0]) for r in runs)
    times = np.unique(np.concatenate([np.asarray(r["t_star"].values, dtype=float)
                                      for r in runs]))
    times = times[(times >= start) & (times < t_end)]
    return np.append(times, t_end)


def _interval_text(rule: str, convention: str, opt: CriteriaOptions) -> str:
    if rule == "fraction":
        return f"{opt.confidence:.0%} percentile bootstrap over replicates"
    return {"symmetric": "symmetric: smallest unstable size -/+ distance to the largest stable "
                         "size below it",
            "bounds": "bounds: largest stable and smallest unstable size"}[convention]


def _compress(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows where a value changes (and the last), for a step-function table."""
    keys = ("critical_size", "lower", "upper", "status")
    kept: list[dict[str, Any]] = []
    for i, row in enumerate(rows):
        if i == 0 or i == len(rows) - 1:
            kept.append(row)
            continue
        previous = kept[-1]
        if any(not _same(row[k], previous[k]) for k in keys):
            kept.append(row)
    return kept


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return (np.isnan(a) and np.isnan(b)) or a == b
    return a == b


def critical_size_time(runs: Sequence[xr.Dataset], t_end: float = 200.0, **options: Any
                       ) -> pd.DataFrame:
    """``L*_c(t*)`` of one condition under the options' rule (module doc).

    ``options`` as for :func:`hcsflow.criteria.verdicts` (its ``replicate_rule`` the rule).
    Columns :data:`TIME_COLUMNS`:
    ``critical_size``, ``lower``, ``upper`` (``d``) and ``status`` as in the critical-size
    table at ``t_end = t_star``; ``interval`` says what the bounds are.
    """
    runs = list(runs)
    base = CriteriaOptions(t_end=t_end, **options)
    method = check_runs(runs, None, base)[0]
    opt = base.for_method(method, BACKENDS[method].criterion)
    criterion = BACKENDS[method].criterion
    by_size = runs_by_size(runs)
    sizes = sorted(by_size)
    grid = _grid(runs, opt.t_end)
    rule = str(opt.replicate_rule)
    interval = _interval_text(rule, criterion.error_convention, opt)
    rows: list[dict[str, Any]] = []
    if rule == "fraction":
        onsets = []
        for size in sizes:
            values = [replicate_series(r, opt).evaluate(opt, strict_slope=False)
                      for r in by_size[size]]
            onsets.append(Onsets(np.array([v[criterion.onset_key] for v in values]),
                                 np.array([v["t_last"] for v in values])))
        events = np.concatenate([o.time[o.observed] for o in onsets])
        at = np.unique(np.concatenate([[grid[0]], events[(events > grid[0])
                                                         & (events <= grid[-1])]]))
        found = fraction_critical_size(sizes, onsets, at, opt.fraction_threshold,
                                       opt.confidence, opt.bootstrap_samples, opt.bootstrap_seed)
        where = np.searchsorted(at, grid, side="right") - 1
        cache: dict[int, dict[str, Any]] = {}
        for t, j in zip(grid, where, strict=True):
            if j not in cache:
                cache[j] = fraction_summary(found, int(j), opt.fraction_threshold,
                                            opt.confidence)
            lc = cache[j]
            rows.append(_row(t, lc, interval))
    else:
        unstable = np.zeros((len(sizes), grid.size), dtype=bool)
        for i, size in enumerate(sizes):
            group = by_size[size]
            if rule == "any":
                for run in group:
                    unstable[i] |= criterion.unstable_over_time(replicate_series(run, opt),
                                                                grid, opt)
            else:
                unstable[i] = criterion.unstable_over_time(mean_series(group, opt), grid, opt)
        cached: dict[bytes, dict[str, Any]] = {}
        for j, t in enumerate(grid):
            key = unstable[:, j].tobytes()
            if key not in cached:
                cached[key] = critical_size(sizes, unstable[:, j], criterion.error_convention)
            rows.append(_row(t, cached[key], interval))
    return pd.DataFrame(_compress(rows), columns=list(TIME_COLUMNS))


def _row(t: float, lc: dict[str, Any], interval: str) -> dict[str, Any]:
    return {"t_star": float(t), "critical_size": float(lc["L_c"]),
            "lower": float(lc["L_c_lower"]), "upper": float(lc["L_c_upper"]),
            "status": lc["status"], "interval": interval}


def _condition_columns(table: pd.DataFrame, key: tuple, record: dict[str, Any] | None
                       ) -> pd.DataFrame:
    front = pd.DataFrame({k: [v] * len(table) for k, v in zip(CONDITION_ATTRS, key, strict=True)},
                         index=table.index)
    parts = [front, table]
    if record is not None:
        parts.append(pd.DataFrame({k: [record[k]] * len(table) for k in OPTION_COLUMNS},
                                  index=table.index))
    return pd.concat(parts, axis=1)


def critical_size_time_table(runs: Sequence[xr.Dataset], t_end: float = 200.0, *,
                             with_fraction: bool = False, **options: Any) -> pd.DataFrame:
    """:func:`critical_size_time` for every condition among ``runs``: condition columns, then
    :data:`TIME_COLUMNS`, then the options (:data:`hcsflow.criteria.OPTION_COLUMNS`, the rule
    in ``replicate_rule``). ``with_fraction``: also the fraction rule's rows (where the
    options' rule is another), told apart by ``replicate_rule``."""
    tables = []
    for key, group in group_by_condition(runs).items():
        variants = [dict(options)]
        if with_fraction and options.get("replicate_rule") != "fraction":
            variants.append({**options, "replicate_rule": "fraction", "time_rule": None})
        for variant in variants:
            variant = {k: v for k, v in variant.items() if v is not None}
            table = critical_size_time(group, t_end=t_end, **variant)
            opt = CriteriaOptions(t_end=t_end, **variant).for_method(
                key[0], BACKENDS[key[0]].criterion)
            tables.append(_condition_columns(table, key, options_record(opt)))
    if not tables:
        raise ValueError("runs must hold at least one run, got none")
    return pd.concat(tables, ignore_index=True)


def onset_tables(runs: Sequence[xr.Dataset], t_end: float = 200.0, **options: Any
                 ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(onsets, fractions)`` of every condition among ``runs`` (module doc).

    ``onsets``: one row per run and onset (``event`` a key of :data:`ONSET_EVENTS`):
    ``onset`` (``t*``, NaN where none), ``flag``, ``observed``, ``censored_at`` (the run's last
    output) and ``criterion_event`` (the onset the method's criterion and the fraction rule
    count). ``fractions``: per size and onset the Kaplan-Meier table
    (:func:`hcsflow.criteria.survival.kaplan_meier`): ``t_star``, ``at_risk``, ``events``,
    ``censored``, ``fraction`` (a step function from each row to the next), ``fraction_se``.
    """
    onset_rows, km_tables = [], []
    for key, group in group_by_condition(runs).items():
        base = CriteriaOptions(t_end=t_end, **options)
        check_runs(group, None, base)
        opt = base.for_method(key[0], BACKENDS[key[0]].criterion)
        criterion = BACKENDS[key[0]].criterion
        events = [e for e in ONSET_EVENTS if e != "t_dphi"
                  or all("dphi_max" in r for r in group)]
        for size, members in runs_by_size(group).items():
            values = [replicate_series(r, opt).evaluate(opt, strict_slope=False)
                      for r in members]
            start = max(float(r["t_star"].values[0]) for r in members)
            for event in events:
                onsets = Onsets(np.array([v[event] for v in values]),
                                np.array([v["t_last"] for v in values]))
                for run, v, seen in zip(members, values, onsets.observed, strict=True):
                    onset_rows.append({
                        **dict(zip(CONDITION_ATTRS, key, strict=True)),
                        "box_length": size, "replicate": int(run.attrs["replicate"]),
                        "seed": int(run.attrs["seed"]), "event": event,
                        "onset": float(v[event]), "flag": v[f"{event}_flag"],
                        "observed": bool(seen), "censored_at": float(v["t_last"]),
                        "criterion_event": event == criterion.onset_key})
                km = kaplan_meier(onsets, start)
                km.insert(0, "event", event)
                km.insert(0, "box_length", size)
                km_tables.append(_condition_columns(km, key, None))
    if not onset_rows:
        raise ValueError("runs must hold at least one run, got none")
    return pd.DataFrame(onset_rows), pd.concat(km_tables, ignore_index=True)
