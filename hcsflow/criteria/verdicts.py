"""The criteria applied to the runs of a study: per-size verdicts, ``L*_c``, the tables.

:func:`assess` takes the runs of one condition (every size and replicate), asks the runs'
backend for its criterion (:mod:`hcsflow.criteria.rules`) and applies it under the options
(:class:`hcsflow.criteria.options.CriteriaOptions`); :func:`assess_tables` and
:func:`write_tables` do that for every condition among a set of runs and write the tables.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
import xarray as xr

from hcsflow.backends import BACKENDS
from hcsflow.criteria.critical_size import critical_size
from hcsflow.criteria.growth import run_growth, size_growth
from hcsflow.criteria.options import OPTION_COLUMNS, CriteriaOptions, options_record
from hcsflow.criteria.series import (
    CONDITION_ATTRS,
    condition_key,
    earliest,
    group_by_condition,
    key_float,
    largest,
    mean_series,
    replicate_series,
)
from hcsflow.criteria.survival import Onsets, fraction_at, fraction_critical_size, fraction_summary
from hcsflow.output import check_variant, run_label, validate_run
from hcsflow.provenance import netcdf_attrs, software_versions
from hcsflow.units import T_END_RTOL, T_STAR_UNITS


def _any_rule_row(per_rep: list[dict[str, Any]], mean_values: dict[str, Any]) -> dict[str, Any]:
    """Per-size values under the ``any`` rule: earliest onsets, largest ratios over replicates
    (the replicate that decides), ``dphi_max`` of the replicate mean (information)."""
    row: dict[str, Any] = {}
    for key in ("t_vv", "t_c", "t_c23"):
        times = [v[key] for v in per_rep]
        row[key] = earliest(times)
        if np.isfinite(row[key]):
            row[f"{key}_flag"] = per_rep[times.index(row[key])][f"{key}_flag"]
        else:
            flags = {v[f"{key}_flag"] for v in per_rep}
            row[f"{key}_flag"] = "starts_above" if "starts_above" in flags else "never"
    for key in ("R1R2_t0", "R1R2_t_end", "P1P2_t0", "P1P2_t_end", "R2R3_t0", "R2R3_t_end",
                "ratio_c_max"):
        row[key] = largest([v[key] for v in per_rep])
    row["dphi_max_at_t_end"] = mean_values["dphi_max_at_t_end"]
    row["dphi_max_slope"] = mean_values["dphi_max_slope"]
    return row




@dataclass(frozen=True)
class CriterionResult:
    """The criterion applied to one condition.

    ``sizes``: one row per box size (``box_length`` in units of ``d``; onset times ``t_vv``,
    ``t_c``, ``t_c23`` in ``d/sqrt(T0)`` with their flags; the ratios at the first output
    (``*_t0``) and at ``t_end``; ``state`` ``"stable"``/``"unstable"``; ...). ``replicates``:
    one row per run with the same quantities for that replicate alone and
    ``meets_criterion_alone``. ``summary``: ``L_c``, ``L_c_lower``, ``L_c_upper``, ``error``,
    ``status``, ``message``, the condition and the criterion options.
    """

    sizes: pd.DataFrame
    replicates: pd.DataFrame
    summary: dict[str, Any] = field(default_factory=dict)

    def to_dataset(self) -> xr.Dataset:
        """The result as a Dataset along ``box_length`` (and ``replicate`` for per-run values)."""
        sizes = self.sizes
        box = sizes["box_length"].to_numpy(dtype=float)
        coords: dict[str, Any] = {
            "box_length": ("box_length", box, {"units": "d", "long_name": "L* = L/d"}),
        }
        t_units = {"units": T_STAR_UNITS}
        specs: dict[str, tuple[str, dict[str, str]]] = {
            "n_replicates": ("int64", {"units": "1"}),
            "unstable": ("bool", {"units": "1", "long_name": "unstable by the method's rule"}),
            "t_vv": ("float64", {**t_units, "long_name": "onset of velocity vortex"}),
            "t_c": ("float64", {**t_units, "long_name": "onset of clustering"}),
            "t_c23": ("float64", {**t_units, "long_name": "first rise of R2/R3 to threshold"}),
            "ratio_c_max": ("float64", {"units": "1", "long_name": "max R1/R2 up to t_end"}),
            "n_replicates_unstable": ("int64", {"units": "1"}),
            "dphi_max_at_t_end": ("float64", {"units": "1"}),
            "dphi_max_slope": ("float64", {"units": "sqrt(T0)/d"}),
        }
        for label in ("R1R2", "P1P2", "R2R3"):
            specs[f"{label}_t0"] = ("float64", {"units": "1", "long_name": f"{label} at t* = 0"})
            specs[f"{label}_t_end"] = ("float64", {"units": "1",
                                                   "long_name": f"{label} at t_end"})
        data_vars: dict[str, Any] = {
            name: (("box_length",), sizes[name].to_numpy(dtype=dtype), attrs)
            for name, (dtype, attrs) in specs.items()
        }
        for name in ("state", "t_vv_flag", "t_c_flag", "t_c23_flag"):
            data_vars[name] = (("box_length",), sizes[name].to_numpy(dtype=str), {})

        reps = self.replicates
        rep_ids = np.unique(reps["replicate"].to_numpy(dtype=np.int64))
        coords["replicate"] = ("replicate", rep_ids, {"units": "1"})
        index_box = {float(b): i for i, b in enumerate(box)}
        index_rep = {int(r): j for j, r in enumerate(rep_ids)}
        per_run = {
            "t_vv": t_units,
            "t_c": t_units,
            "t_c23": t_units,
            "ratio_c_max": {"units": "1"},
            "R1R2_t0": {"units": "1"},
            "P1P2_t0": {"units": "1"},
            "meets_criterion_alone": {"units": "1", "long_name": "1: this replicate alone"},
        }
        for name, attrs in per_run.items():
            grid = np.full((box.size, rep_ids.size), np.nan)
            for _, row in reps.iterrows():
                value = float(row[name])
                grid[index_box[float(row["box_length"])], index_rep[int(row["replicate"])]] = value
            data_vars[f"replicate_{name}"] = (("box_length", "replicate"), grid, dict(attrs))
        attrs_out = {**netcdf_attrs(self.summary), **software_versions()}
        return xr.Dataset(data_vars=data_vars, coords=coords, attrs=attrs_out)


def check_runs(runs: list[xr.Dataset], method: str | None, opt: CriteriaOptions) -> tuple:
    """Check the runs of one condition; return ``(method, phi, restitution, re_t0, rho_star)``."""
    if not runs:
        raise ValueError("runs must hold at least one run, got none")
    if method is not None and method not in BACKENDS:
        raise ValueError(f"method = {method!r} is not one of {list(BACKENDS)}")
    problems = [f"{run_label(r)}: {p}" for r in runs for p in validate_run(r)]
    if problems:
        lines = "\n".join(f"  - {p}" for p in problems)
        raise ValueError(f"runs do not meet the run-output contract:\n{lines}")
    keys = {condition_key(r) for r in runs}
    if len(keys) > 1:
        listed = "; ".join(
            ", ".join(f"{k}={v!r}" for k, v in zip(CONDITION_ATTRS, key, strict=True))
            for key in sorted(keys)
        )
        raise ValueError(
            f"runs span {len(keys)} conditions ({listed}); assess takes one condition "
            "(use assess_many to group them)"
        )
    key = next(iter(keys))
    if method is not None and method != key[0]:
        raise ValueError(f"method = {method!r} contradicts the runs' method {key[0]!r}")
    check_variant(runs, opt.spectrum)
    short = [
        f"{run_label(r)} ends at t* = {float(r['t_star'].values[-1]):g}"
        for r in runs
        if float(r["t_star"].values[-1]) < opt.t_end * (1.0 - T_END_RTOL)
    ]
    if short:
        raise ValueError(
            f"t_end = {opt.t_end:g} lies beyond the end of {len(short)} run(s): "
            + "; ".join(short)
        )
    for name in BACKENDS[key[0]].criterion.required_variables:
        lacking = [run_label(r) for r in runs if name not in r]
        if lacking:
            raise ValueError(f"method {key[0]!r} needs {name}; missing in {lacking}")
    return key


def runs_by_size(runs: Sequence[xr.Dataset]) -> dict[float, list[xr.Dataset]]:
    """The runs of one condition by box size (sizes increasing), each size's runs in replicate
    order; ValueError for a replicate that appears twice at one size."""
    by_size: dict[float, list[xr.Dataset]] = {}
    for run in runs:
        by_size.setdefault(key_float(run.attrs["box_length"]), []).append(run)
    for size, group in by_size.items():
        ids = [int(r.attrs["replicate"]) for r in group]
        dup = sorted({i for i in ids if ids.count(i) > 1})
        if dup:
            raise ValueError(f"box_length = {size:g} has duplicate replicate(s) {dup}")
        group.sort(key=lambda r: int(r.attrs["replicate"]))
    return dict(sorted(by_size.items()))


def assess(
    runs: Sequence[xr.Dataset],
    method: str | None = None,
    t_end: float = 200.0,
    **options: Any,
) -> CriterionResult:
    """Apply the criterion of ``method`` to the runs of one condition (see module doc).

    Parameters
    ----------
    runs
        Run-output contract datasets (:func:`hcsflow.output.read_run`): every size and replicate of
        one condition ``(method, phi, restitution, re_t0, rho_star)``.
    method
        ``"dns"``, ``"cfd_dem"`` or ``"tfm"``; ``None`` takes it from the runs' ``method``.
    t_end
        Time ``t*`` (units ``d/sqrt(T0)``) by which (or at which) the instability is judged
        (paper: 200). Every run must reach it.
    **options
        The other fields of :class:`CriteriaOptions` (``spectrum``, ``momentum``,
        ``ratio_threshold``, ``time_rule``, ``replicate_rule``, ``dphi_threshold``,
        ``slope_window``, ``count_initial``); unset rules are the method's paper rules.

    Raises
    ------
    ValueError
        For bad options (named with the allowed values), runs that break the contract, runs of
        more than one condition, duplicate (box_length, replicate), a ``method`` that contradicts
        the runs, a spectrum variant a run does not hold, or a run that ends before ``t_end``.
    """
    runs = list(runs)
    base = CriteriaOptions(t_end=t_end, **options)
    run_method, phi, restitution, re_t0, rho_star = check_runs(runs, method, base)
    method = run_method
    opt = base.for_method(method, BACKENDS[method].criterion)

    by_size = runs_by_size(runs)

    criterion = BACKENDS[method].criterion
    size_rows: list[dict[str, Any]] = []
    rep_rows: list[dict[str, Any]] = []
    onsets: list[Onsets] = []
    for size in sorted(by_size):
        size_row, group_rows, size_onsets = _judge_size(size, by_size[size], criterion, opt)
        size_rows.append(size_row)
        rep_rows.extend(group_rows)
        onsets.append(size_onsets)

    sizes_df = pd.DataFrame(size_rows)
    reps_df = pd.DataFrame(rep_rows)
    if opt.replicate_rule == "fraction":
        found = fraction_critical_size(sorted(by_size), onsets, [opt.t_end],
                                       opt.fraction_threshold, opt.confidence,
                                       opt.bootstrap_samples, opt.bootstrap_seed)
        lc = fraction_summary(found, 0, opt.fraction_threshold, opt.confidence)
        convention = "interpolated"
    else:
        lc = critical_size(sizes_df["box_length"], sizes_df["unstable"],
                           criterion.error_convention)
        convention = criterion.error_convention
    summary: dict[str, Any] = {
        "method": method,
        "phi": phi,
        "restitution": restitution,
        "re_t0": re_t0,
        "rho_star": rho_star,
        "L_c": lc["L_c"],
        "L_c_lower": lc["L_c_lower"],
        "L_c_upper": lc["L_c_upper"],
        "error": lc["error"],
        "status": lc["status"],
        "message": f"{method}: {lc['message']}",
        "stable_sizes": lc["stable_sizes"],
        "unstable_sizes": lc["unstable_sizes"],
        "non_monotone_sizes": lc["non_monotone_sizes"],
        "n_sizes": len(size_rows),
        "n_runs": len(runs),
        "error_convention": convention,
        "criterion": criterion.describe(opt),
        "onset_note": criterion.onset_note,
        "converted_runs": sum("spectra_converted_from" in r.attrs for r in runs),
        **options_record(opt),
    }
    return CriterionResult(sizes=sizes_df, replicates=reps_df, summary=summary)


def _judge_size(size: float, group: Sequence[xr.Dataset], criterion: Any, opt: CriteriaOptions
                ) -> tuple[dict[str, Any], list[dict[str, Any]], Onsets]:
    """The verdict on one box size from its replicates: the size's row, one row per run and
    the replicates' onsets of the criterion (censored at each run's end).

    Every replicate is judged alone; the size is unstable if any is (``replicate_rule``
    ``any``), if the replicate-mean series is (``mean``), or if the Kaplan-Meier fraction of
    replicates with an onset by ``t_end`` reaches ``fraction_threshold`` (``fraction``; the
    size's onset times are then the times that fraction is reached).
    """
    strict = criterion.needs_slope
    per_rep, rep_rows = [], []
    for run in group:
        values = replicate_series(run, opt).evaluate(opt, strict_slope=strict)
        alone = criterion.unstable(values, opt)
        growth = run_growth(run, values, opt, criterion.growth_anchor, criterion.theory_rate)
        per_rep.append({**values, "alone": alone, **growth})
        rep_rows.append({"box_length": size, "replicate": int(run.attrs["replicate"]),
                         "seed": int(run.attrs["seed"]), **values,
                         "meets_criterion_alone": alone, **growth})
    n_unstable = sum(v["alone"] for v in per_rep)
    onsets = Onsets(np.array([v[criterion.onset_key] for v in per_rep], dtype=float),
                    np.array([v["t_last"] for v in per_rep], dtype=float))
    fraction = float(fraction_at(onsets, [opt.t_end])[0])
    mean_values = mean_series(group, opt).evaluate(
        opt, strict_slope=strict and opt.replicate_rule == "mean")
    if opt.replicate_rule == "any":
        row = _any_rule_row(per_rep, mean_values)
        is_unstable = n_unstable > 0
    elif opt.replicate_rule == "mean":
        row = mean_values
        is_unstable = criterion.unstable(row, opt)
    else:
        row = {**mean_values, **_fraction_onsets(per_rep, opt)}
        is_unstable = fraction >= opt.fraction_threshold
    size_row = {"box_length": size, "n_replicates": len(group),
                "state": "unstable" if is_unstable else "stable", "unstable": is_unstable,
                **row, "n_replicates_unstable": n_unstable, "fraction_clustered": fraction,
                **size_growth(per_rep, opt.confidence)}
    return size_row, rep_rows, onsets


def _fraction_onsets(per_rep: list[dict[str, Any]], opt: CriteriaOptions) -> dict[str, Any]:
    """The fraction rule's onset times of a size: for each onset (``t_vv``, ``t_c``, ``t_c23``,
    ``t_dphi``), the first time the Kaplan-Meier fraction of replicates past it reaches
    ``fraction_threshold`` (NaN, flag ``never``, if it does not within the runs)."""
    out: dict[str, Any] = {}
    ends = np.array([v["t_last"] for v in per_rep], dtype=float)
    for key in ("t_vv", "t_c", "t_c23", "t_dphi"):
        times = np.array([v[key] for v in per_rep], dtype=float)
        onsets = Onsets(times, ends)
        candidates = np.unique(times[onsets.observed])
        reached = candidates[fraction_at(onsets, candidates) >= opt.fraction_threshold]
        out[key] = float(reached[0]) if reached.size else math.nan
        out[f"{key}_flag"] = "crossed" if reached.size else "never"
    return out


def _with_condition(table: pd.DataFrame, summary: Mapping[str, Any]) -> pd.DataFrame:
    """``table`` with the condition columns in front and the criterion options behind."""
    def columns(keys: Sequence[str]) -> pd.DataFrame:
        return pd.DataFrame({k: [summary[k]] * len(table) for k in keys}, index=table.index)

    return pd.concat([columns(CONDITION_ATTRS), table, columns((*OPTION_COLUMNS, "onset_note"))],
                     axis=1)


def assess_tables(runs: Sequence[xr.Dataset], t_end: float = 200.0, **options: Any
                  ) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """:func:`assess` for every condition among ``runs`` (grouped by :func:`condition_key`).

    Returns ``(sizes, replicates, summary)``: the per-size and per-run tables of every condition
    (condition columns first, the criterion options last) and one summary row per condition.
    """
    if "method" in options:
        raise ValueError("the method is taken from the runs; do not pass method=")
    results = [assess(group, t_end=t_end, **options)
               for group in group_by_condition(runs).values()]
    if not results:
        raise ValueError("runs must hold at least one run, got none")
    sizes = pd.concat([_with_condition(r.sizes, r.summary) for r in results], ignore_index=True)
    reps = pd.concat([_with_condition(r.replicates, r.summary) for r in results],
                     ignore_index=True)
    return sizes, reps, pd.DataFrame([r.summary for r in results])


def assess_many(runs: Sequence[xr.Dataset], **kwargs: Any) -> pd.DataFrame:
    """One summary row per condition among ``runs``; ``kwargs`` as for :func:`assess`."""
    return assess_tables(runs, **kwargs)[2]
