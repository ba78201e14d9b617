"""The paper's Figs. 1 and 2: the critical size ``L*_c`` of every method with its error bar.

Input: the critical-size tables ``results/tables/<study>_critical_size.csv``
(:func:`hcsflow.criteria.write_tables`), one row per condition. Each condition is drawn by what
its row knows (:func:`critical_size_rows`):

- ``L_c`` set (``bracketed``, and ``non_monotone`` with a stable size below the smallest unstable
  one): a point at ``L_c`` with an error bar from ``L_c_lower`` to ``L_c_upper``: symmetric
  ``L_c -/+ error`` for the DNS convention (``symmetric``), the largest stable and the smallest
  unstable size for CFD-DEM and KT-TFM (``bounds``), so asymmetric where ``L_c`` is not their
  mean. ``non_monotone`` points are drawn open.
- only ``L_c_lower`` (``all_stable``: every size stable, ``L*_c`` above the largest): a bar at the
  bound and an arrow pointing up from it;
- only ``L_c_upper`` (``all_unstable``: every size unstable, ``L*_c`` at or below the smallest;
  or ``non_monotone`` without a stable size below): a bar at the bound and an arrow pointing down.

Points of different methods at one condition are offset slightly along the x axis (2% of its
span per method) so that their bars do not hide each other; the written table keeps both the
condition's value (``x``) and the drawn position (``x_plot``).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.lines import Line2D

from hcsflow.figures._common import (
    METHOD_STYLES,
    FigureResult,
    check_outputs,
    data_path,
    fmt_values,
    matches,
    method_style,
    plt,
    read_tables,
    save_figure,
    write_csv,
)

#: Columns a critical-size table must have.
REQUIRED_COLUMNS: tuple[str, ...] = (
    "method", "phi", "restitution", "re_t0", "rho_star", "L_c", "L_c_lower", "L_c_upper",
    "error", "status", "error_convention",
)
CONDITION: tuple[str, ...] = ("method", "phi", "restitution", "re_t0", "rho_star")
#: Arrow length in points (independent of the axis scale).
ARROW_POINTS = 26.0
#: Offset between the methods along x, as a fraction of the span of the x values.
DODGE_FRACTION = 0.02

_CONVENTION_TEXT = {
    "symmetric": "L*_c -/+ error (L*_c the smallest unstable size, error its distance to the "
                 "largest stable size below it)",
    "bounds": "from the largest stable to the smallest unstable size (L*_c their mean)",
    "interpolated": "the bootstrap interval over replicates of the fraction rule (L*_c where "
                    "the fraction clustered crosses its threshold, linear in L*)",
}


def _finite(value: Any) -> bool:
    try:
        return bool(np.isfinite(float(value)))
    except (TypeError, ValueError):
        return False


def critical_size_rows(table: pd.DataFrame) -> pd.DataFrame:
    """How each row of a critical-size table is drawn: ``y`` (the point, or the known bound),
    ``bar_lower`` and ``bar_upper`` (the error bar's ends, NaN without a bar), ``arrow``
    (``up``: L*_c above ``y``; ``down``: at or below ``y``; ``none``), ``drawn`` and ``note``."""
    out = table.copy()
    ys, lows, highs, arrows, drawn, notes = [], [], [], [], [], []
    for _, row in table.iterrows():
        lc, lo, hi, err = (float(row[c]) if _finite(row[c]) else np.nan
                           for c in ("L_c", "L_c_lower", "L_c_upper", "error"))
        note = ""
        if np.isfinite(lc):
            if not np.isfinite(lo) and np.isfinite(err):
                lo = lc - err
            if not np.isfinite(hi) and np.isfinite(err):
                hi = lc + err
            y, arrow = lc, "none"
            if not (np.isfinite(lo) and np.isfinite(hi)):
                note = "no error bar in the table"
                lo = hi = np.nan
        elif np.isfinite(lo) and not np.isfinite(hi):
            y, arrow, lo = lo, "up", np.nan
        elif np.isfinite(hi) and not np.isfinite(lo):
            y, arrow, hi = hi, "down", np.nan
        else:
            y, arrow, lo, hi = np.nan, "none", np.nan, np.nan
            note = "neither L*_c nor a bound in the table: not drawn"
        ys.append(y)
        lows.append(lo)
        highs.append(hi)
        arrows.append(arrow)
        drawn.append(bool(np.isfinite(y)))
        notes.append(note)
    out["y"] = ys
    out["bar_lower"] = lows
    out["bar_upper"] = highs
    out["arrow"] = arrows
    out["drawn"] = drawn
    out["note"] = notes
    return out


def _select(table: pd.DataFrame, rho_star: float | None) -> pd.DataFrame:
    if rho_star is not None:
        table = table[matches(table["rho_star"], rho_star)]
    values = sorted(set(np.round(table["rho_star"].astype(float), 9)))
    if len(values) > 1:
        raise ValueError(f"the tables hold rho* = {fmt_values(values)}; a figure shows one rho*: "
                         "pass rho_star (--rho-star) or tables of one rho*")
    keys = table[list(CONDITION)].astype({"method": str}).round(
        {"phi": 9, "restitution": 9, "re_t0": 9, "rho_star": 9})
    dup = keys.duplicated(keep=False)
    if dup.any():
        rows = table[dup]
        listed = "; ".join(
            f"{r.method} phi={r.phi:g} e={r.restitution:g} Re_T0={r.re_t0:g} ({r.source})"
            for r in rows.itertuples())
        raise ValueError(f"a condition appears more than once in the tables: {listed}; pass one "
                         "table per study and one study per condition")
    return table


def _draw_panel(ax: Any, rows: pd.DataFrame, x_name: str, dodge: float,
                methods: Sequence[str]) -> None:
    for k, method in enumerate(methods):
        style = method_style(method)
        part = rows[(rows["method"] == method) & rows["drawn"]].sort_values(x_name)
        if part.empty:
            continue
        offset = (k - (len(methods) - 1) / 2.0) * dodge
        x_plot = part[x_name].astype(float) + offset
        rows.loc[part.index, "x_plot"] = x_plot
        values = part[part["arrow"] == "none"]
        for is_open, sub in ((False, values[values["status"] != "non_monotone"]),
                             (True, values[values["status"] == "non_monotone"])):
            if sub.empty:
                continue
            y = sub["y"].to_numpy(float)
            bars = np.vstack([y - sub["bar_lower"].to_numpy(float),
                              sub["bar_upper"].to_numpy(float) - y])
            ax.errorbar(x_plot[sub.index], y, yerr=np.nan_to_num(bars, nan=0.0),
                        fmt=style["marker"], color=style["color"], ms=6, capsize=3, lw=1.2,
                        mfc="white" if is_open else style["color"], ls="none",
                        gid=f"{method}:{'non_monotone' if is_open else 'value'}")
        bounds = part[part["arrow"] != "none"]
        for idx, row in bounds.iterrows():
            x, y = float(x_plot[idx]), float(row["y"])
            ax.plot([x], [y], marker="_", ms=12, mew=2.0, color=style["color"], ls="none",
                    gid=f"{method}:bound")
            ax.plot([x], [y], marker=style["marker"], ms=4.5, color=style["color"], ls="none")
            sign = 1.0 if row["arrow"] == "up" else -1.0
            ax.annotate("", xy=(x, y), xycoords="data", xytext=(0.0, sign * ARROW_POINTS),
                        textcoords="offset points", annotation_clip=False,
                        arrowprops={"arrowstyle": "<|-", "color": style["color"], "lw": 1.5,
                                    "shrinkA": 0.0, "shrinkB": 0.0},
                        gid=f"{method}:arrow_{row['arrow']}")


def re_trend_notes(rows: pd.DataFrame) -> list[str]:
    """Where a method's ``L*_c`` falls as ``Re_T0`` rises at one (phi, e): the paper's Fig. 2
    trend is the opposite ("L*_c decreases with decreasing e and Re_T0"). Compared by the drawn
    value (``L_c``, or the bound of an open condition); where the higher Re_T0's condition is
    open upwards (every size stable, ``L*_c`` only known to exceed its bound) no fall is read.
    A fall that the bounds also show (the higher Re_T0's upper bound below the lower one's
    lower bound) is called certain."""
    notes = []
    drawn = rows[rows["drawn"]]
    for (method, phi, e), part in drawn.groupby(["method", "phi", "restitution"], sort=True):
        part = part.sort_values("re_t0")
        values = part[["re_t0", "y", "L_c_lower", "L_c_upper", "arrow"]].to_numpy()
        for (re_a, y_a, lo_a, _hi_a, arrow_a), (re_b, y_b, _lo_b, hi_b, arrow_b) in zip(
                values[:-1], values[1:], strict=True):
            falls = float(y_b) < float(y_a)
            # an open condition at the higher Re_T0 (every size stable: L*_c above its bound)
            # shows no fall; two open ones below the smallest size neither
            if not falls or arrow_b == "up" or (arrow_a == "down" and arrow_b == "down"):
                continue
            certain = np.isfinite(float(hi_b)) and np.isfinite(float(lo_a)) and (
                float(hi_b) < float(lo_a) or (arrow_b == "down" and float(y_b) <= float(lo_a)))
            notes.append(
                f"{method_style(str(method))['label']} at phi {float(phi):g}, e {float(e):g}: "
                f"L*_c falls from {float(y_a):g} at Re_T0 {float(re_a):g} to {float(y_b):g} at "
                f"Re_T0 {float(re_b):g}, against the paper's trend (L*_c grows with Re_T0)"
                + ("; the bounds do not overlap" if certain else "; within the bounds"))
    return notes


def _critical_size_figure(
    summaries: Sequence[str | os.PathLike[str] | pd.DataFrame],
    outputs: Sequence[str | os.PathLike[str]],
    data: str | os.PathLike[str] | None,
    *,
    x_name: str,
    x_label: str,
    row_key: tuple[str, Sequence[float]] | None,
    col_key: tuple[str, Sequence[float]],
    fixed: dict[str, float],
    rho_star: float | None,
    title: str,
) -> FigureResult:
    outs = check_outputs(outputs)
    table = read_tables(summaries, REQUIRED_COLUMNS, "critical-size table")
    n_read = len(table)
    for name, value in fixed.items():
        table = table[matches(table[name], value)]
    row_values = list(row_key[1]) if row_key else [None]
    col_values = list(col_key[1])
    keep = np.zeros(len(table), dtype=bool)
    for value in col_values:
        keep |= matches(table[col_key[0]], value)
    if row_key:
        in_rows = np.zeros(len(table), dtype=bool)
        for value in row_values:
            in_rows |= matches(table[row_key[0]], value)
        keep &= in_rows
    if not keep.any():
        raise ValueError(f"no row of the critical-size tables is a condition of this figure "
                         f"({_describe(fixed, row_key, col_key)}); the tables hold "
                         f"{_conditions(read_tables(summaries, REQUIRED_COLUMNS, 'table'))}")
    table = _select(table[keep], rho_star)
    n_ignored = n_read - len(table)
    rows = critical_size_rows(table.reset_index(drop=True))
    rows["x"] = rows[x_name].astype(float)
    rows["x_plot"] = np.nan
    rows["panel"] = ""

    known = [m for m in METHOD_STYLES if m in set(rows["method"])]
    methods = known + sorted(set(rows["method"]) - set(known))
    xs = rows["x"].to_numpy(float)
    span = float(np.ptp(xs)) if xs.size > 1 and np.ptp(xs) > 0 else (abs(xs[0]) if xs.size else 1)
    dodge = DODGE_FRACTION * span

    n_r, n_c = len(row_values), len(col_values)
    fig, axes = plt.subplots(n_r, n_c, figsize=(4.6 * n_c, 3.7 * n_r + 0.6), sharey=True,
                             squeeze=False)
    for i, rv in enumerate(row_values):
        for j, cv in enumerate(col_values):
            ax = axes[i, j]
            mask = matches(rows[col_key[0]], cv)
            label = f"{_symbol(col_key[0])} = {cv:g}"
            if row_key:
                mask &= matches(rows[row_key[0]], rv)
                label = f"{_symbol(row_key[0])} = {rv:g}, " + label
            label += "".join(f", {_symbol(k)} = {v:g}" for k, v in fixed.items())
            rows.loc[mask, "panel"] = label
            panel = rows.loc[mask].copy()
            _draw_panel(ax, panel, x_name, dodge, methods)
            rows.loc[mask, "x_plot"] = panel["x_plot"]
            ax.set_title(label, fontsize=10)
            ax.grid(True, alpha=0.3)
            if panel.empty or not panel["drawn"].any():
                ax.text(0.5, 0.5, "no condition in the tables", ha="center", va="center",
                        transform=ax.transAxes, fontsize=9, color="0.4")
            if i == n_r - 1:
                ax.set_xlabel(x_label)
            if j == 0:
                ax.set_ylabel("critical size L*_c = L_c/d")
    ticks = sorted(set(np.round(xs, 9)))
    drawn_y = rows.loc[rows["drawn"], ["y", "bar_lower", "bar_upper"]].to_numpy(float)
    for ax in axes.flat:
        if ticks:
            ax.set_xticks(ticks)
            pad = 0.12 * span if len(ticks) > 1 else 0.2 * span
            ax.set_xlim(min(ticks) - pad, max(ticks) + pad)
    finite = drawn_y[np.isfinite(drawn_y)]
    if finite.size:
        lo, hi = float(finite.min()), float(finite.max())
        yspan = max(hi - lo, 0.2 * hi, 1.0)
        axes[0, 0].set_ylim(max(0.0, lo - 0.25 * yspan), hi + 0.25 * yspan)

    handles = [Line2D([], [], marker=method_style(m)["marker"], color=method_style(m)["color"],
                      ls="none", label=method_style(m)["label"]) for m in methods]
    arrows = set(rows.loc[rows["drawn"], "arrow"])
    if "up" in arrows:
        handles.append(Line2D([], [], marker=r"$\uparrow$", color="k", ls="none", ms=10,
                              label="L*_c above (all sizes stable)"))
    if "down" in arrows:
        handles.append(Line2D([], [], marker=r"$\downarrow$", color="k", ls="none", ms=10,
                              label="L*_c at or below (all unstable)"))
    if (rows["drawn"] & (rows["status"] == "non_monotone") & (rows["arrow"] == "none")).any():
        handles.append(Line2D([], [], marker="o", mfc="white", color="k", ls="none",
                              label="non-monotone verdicts"))
    if handles:
        axes[0, -1].legend(handles=handles, fontsize=7.5, loc="best", framealpha=0.85)
    import textwrap

    # wrapped to the figure's width, so a one-panel figure keeps its whole title
    width = int(fig.get_figwidth() * 14)
    fig.suptitle("\n".join(textwrap.wrap(title, width)), fontsize=10)
    fig.tight_layout()

    caption = _caption(title, rows, methods, n_ignored)
    if x_name == "re_t0":
        notes = re_trend_notes(rows)
        if notes:
            caption += " " + " ".join(n + "." for n in notes)
            fig.text(0.01, 0.005, "\n".join(textwrap.wrap("; ".join(notes), width + 20)),
                     fontsize=7, color="#a00", va="bottom")
            fig.subplots_adjust(bottom=min(0.4, 0.2 + 0.04 * len(notes)))
    columns = ["panel", "method", "phi", "restitution", "re_t0", "rho_star", "x", "x_plot",
               "status", "error_convention", "L_c", "L_c_lower", "L_c_upper", "error", "y",
               "bar_lower", "bar_upper", "arrow", "drawn", "note",
               *[c for c in ("t_end", "message") if c in rows.columns], "source"]
    plotted = rows[columns].sort_values(["panel", "method", "x"]).reset_index(drop=True)
    images = save_figure(fig, outs)
    data_file = write_csv(plotted, data_path(outs, data, ".csv"))
    return FigureResult(images=images, data=data_file, caption=caption, table=plotted,
                        figure=fig)


def _describe(fixed: dict[str, float], row_key: tuple[str, Sequence[float]] | None,
              col_key: tuple[str, Sequence[float]]) -> str:
    parts = [f"{_symbol(k)} = {v:g}" for k, v in fixed.items()]
    for key in (row_key, col_key):
        if key:
            parts.append(f"{_symbol(key[0])} in {{{fmt_values(key[1])}}}")
    return ", ".join(parts)


def _conditions(table: pd.DataFrame) -> str:
    return "; ".join(f"{r.method} phi={r.phi:g} e={r.restitution:g} Re_T0={r.re_t0:g}"
                     for r in table.drop_duplicates(list(CONDITION)).itertuples())


def _symbol(name: str) -> str:
    return {"phi": "phi", "restitution": "e", "re_t0": "Re_T0", "rho_star": "rho*"}[name]


def _caption(title: str, rows: pd.DataFrame, methods: Sequence[str], n_ignored: int) -> str:
    parts = [title + "."]
    for method in methods:
        style = method_style(method)
        sub = rows[rows["method"] == method]
        conventions = sorted(set(sub["error_convention"].astype(str)))
        bars = "; ".join(_CONVENTION_TEXT.get(c, c) for c in conventions)
        t_end = ""
        if "t_end" in sub.columns and sub["t_end"].notna().any():
            t_end = f", stability judged by t* = {fmt_values(sorted(set(sub['t_end'])))}"
        parts.append(f"{style['label']} ({style['shape']}, {int(sub['drawn'].sum())} "
                     f"condition(s){t_end}): error bars {bars}.")
    n_up = int((rows["drawn"] & (rows["arrow"] == "up")).sum())
    n_down = int((rows["drawn"] & (rows["arrow"] == "down")).sum())
    if n_up:
        parts.append(f"Arrows up ({n_up}): every size stable; the bar is the largest size "
                     "simulated and L*_c lies above it.")
    if n_down:
        parts.append(f"Arrows down ({n_down}): every size unstable (or no stable size below the "
                     "smallest unstable one); the bar is the smallest unstable size and L*_c "
                     "lies at or below it.")
    n_nm = int((rows["status"] == "non_monotone").sum())
    if n_nm:
        parts.append(f"{n_nm} condition(s) had non-monotone verdicts (a stable size above an "
                     "unstable one), drawn by the paper's rule with open markers.")
    not_drawn = rows[~rows["drawn"]]
    if len(not_drawn):
        parts.append(f"{len(not_drawn)} condition(s) had neither L*_c nor a bound and are not "
                     "drawn.")
    parts.append("Methods are offset slightly along x for legibility.")
    if n_ignored:
        parts.append(f"{n_ignored} table row(s) of other conditions are not shown.")
    return " ".join(parts)


def fig1_critical_size_phi(
    summaries: Sequence[str | os.PathLike[str] | pd.DataFrame],
    outputs: Sequence[str | os.PathLike[str]],
    *,
    re_t0: float = 5.0,
    restitutions: Sequence[float] = (0.9, 0.8),
    rho_star: float | None = None,
    data: str | os.PathLike[str] | None = None,
) -> FigureResult:
    """Fig. 1: ``L*_c`` against phi at ``Re_T0 = re_t0``, one panel per restitution (left to
    right), one series per method with its error bars and arrows (module doc).

    ``summaries``: critical-size tables (CSV paths or DataFrames); rows of other ``Re_T0`` or
    restitutions are ignored. ``outputs``: image paths (.png, .svg, .pdf). ``data``: the CSV of
    the plotted numbers (default ``<first output stem>.csv`` beside it). ``rho_star``: the density
    ratio to show (default: the tables' only one).
    """
    es = list(restitutions)
    return _critical_size_figure(
        summaries, outputs, data, x_name="phi", x_label="solids fraction phi", row_key=None,
        col_key=("restitution", es), fixed={"re_t0": float(re_t0)}, rho_star=rho_star,
        title=f"Critical size for the onset of clustering against phi at Re_T0 = {re_t0:g}, "
              f"e = {fmt_values(es)} (left to right)")


def fig2_critical_size_re(
    summaries: Sequence[str | os.PathLike[str] | pd.DataFrame],
    outputs: Sequence[str | os.PathLike[str]],
    *,
    phis: Sequence[float] = (0.2, 0.3),
    restitutions: Sequence[float] = (0.9, 0.8),
    rho_star: float | None = None,
    data: str | os.PathLike[str] | None = None,
) -> FigureResult:
    """Fig. 2: ``L*_c`` against ``Re_T0``, one row of panels per phi (top to bottom) and one
    column per restitution (left to right), the conventions of Fig. 1.

    Arguments as :func:`fig1_critical_size_phi`; rows of other phi or restitutions are ignored.
    """
    ps, es = list(phis), list(restitutions)
    return _critical_size_figure(
        summaries, outputs, data, x_name="re_t0", x_label="initial thermal Reynolds number Re_T0",
        row_key=("phi", ps), col_key=("restitution", es), fixed={}, rho_star=rho_star,
        title=f"Critical size for the onset of clustering against Re_T0, phi = {fmt_values(ps)} "
              f"(top to bottom), e = {fmt_values(es)} (left to right)")
