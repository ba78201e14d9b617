"""``L*_c`` against the time at which the runs are judged: a panel per condition
``(phi, e, Re_T0)``, a colour per method, from the tables
``results/tables/<study>_critical_size_time.csv`` (:func:`hcsflow.criteria.
critical_size_time_table`).

Each method is drawn under two rules: the fraction rule (solid line, ``L*_c`` where the
fraction of replicates clustered by ``t*`` crosses its threshold, with its bootstrap interval
shaded) and the study's own rule (dashed line: the paper's rule of the method, with its bounds
as a hatched band). The tables are step functions (a row holds until the next), drawn as steps.
Where a rule finds every size stable by ``t*`` (``L*_c`` above the largest size) or unstable,
the line is absent and the band runs to the known bound: the caption counts those times. The
paper's decision time ``t* = 200`` is marked.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np
import pandas as pd
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from hcsflow.figures._common import (
    METHOD_STYLES,
    FigureResult,
    check_outputs,
    data_path,
    method_style,
    plt,
    read_tables,
    save_figure,
    write_csv,
)

REQUIRED_COLUMNS: tuple[str, ...] = (
    "method", "phi", "restitution", "re_t0", "replicate_rule", "t_star", "critical_size",
    "lower", "upper", "status",
)
#: The paper's decision time, marked in every panel.
PAPER_T_STAR = 200.0


def _steps(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The step function (a value holds until the next time) as a polyline."""
    if t.size == 0:
        return t, y
    tt = np.repeat(t, 2)[1:]
    yy = np.repeat(y, 2)[:-1]
    return tt, yy


def critical_size_time_figure(
    tables: Sequence[str | os.PathLike[str] | pd.DataFrame],
    outputs: Sequence[str | os.PathLike[str]],
    *,
    data: str | os.PathLike[str] | None = None,
    mark_t_star: float = PAPER_T_STAR,
) -> FigureResult:
    """``L*_c(t*)`` of every condition and method in ``tables`` (module doc).

    ``outputs``: image paths (.png, .svg, .pdf); ``data``: the CSV of the drawn rows (default
    ``<first output stem>.csv``). ValueError if the tables hold no row.
    """
    outs = check_outputs(outputs)
    table = read_tables(tables, REQUIRED_COLUMNS, "L*_c(t*) table")
    if table.empty:
        raise ValueError("the L*_c(t*) tables hold no row")
    conditions = sorted({(float(r.phi), float(r.restitution), float(r.re_t0))
                         for r in table.itertuples()}, key=lambda c: (c[2], -c[1], c[0]))
    n = len(conditions)
    cols = min(n, 3)
    rows_n = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows_n, cols, figsize=(max(4.3 * cols, 8.0), 3.3 * rows_n + 1.0),
                             squeeze=False, sharex=False)
    known = [m for m in METHOD_STYLES if m in set(table["method"])]
    methods = known + sorted(set(table["method"]) - set(known))
    notes: list[str] = []
    for idx, (phi, e, re) in enumerate(conditions):
        ax = axes[idx // cols][idx % cols]
        here = table[np.isclose(table["phi"], phi) & np.isclose(table["restitution"], e)
                     & np.isclose(table["re_t0"], re)]
        sizes_max = []
        for method in methods:
            style = method_style(method)
            for rule_is_fraction in (True, False):
                part = here[(here["method"] == method)
                            & ((here["replicate_rule"] == "fraction") == rule_is_fraction)]
                if part.empty:
                    continue
                part = part.sort_values("t_star")
                t = part["t_star"].to_numpy(float)
                lc = part["critical_size"].to_numpy(float)
                lo = part["lower"].to_numpy(float)
                hi = part["upper"].to_numpy(float)
                sizes_max += [v for v in (*lo, *hi) if np.isfinite(v)]
                ts, ys = _steps(t, lc)
                _, los = _steps(t, lo)
                _, his = _steps(t, hi)
                top = np.nanmax(np.concatenate([lo, hi, lc])) if np.isfinite(
                    np.concatenate([lo, hi, lc])).any() else np.nan
                band_lo = np.where(np.isfinite(los), los, np.nan)
                band_hi = np.where(np.isfinite(his), his, top)
                if rule_is_fraction:
                    ax.fill_between(ts, band_lo, band_hi, color=style["color"], alpha=0.18,
                                    lw=0, step=None)
                    ax.plot(ts, ys, color=style["color"], lw=1.6, gid=f"{method}:fraction")
                else:
                    ax.fill_between(ts, band_lo, band_hi, facecolor="none",
                                    edgecolor=style["color"], hatch="///", alpha=0.35, lw=0)
                    ax.plot(ts, ys, color=style["color"], lw=1.2, ls="--",
                            gid=f"{method}:{part['replicate_rule'].iloc[0]}")
                # no L*_c (every size stable, or unstable): the known bound, thin and dotted
                bound = np.where(np.isfinite(lc), np.nan, np.where(np.isfinite(lo), lo, hi))
                _, bounds = _steps(t, bound)
                ax.plot(ts, bounds, color=style["color"], lw=0.9, ls=":",
                        gid=f"{method}:bound")
                open_share = float(np.mean(~np.isfinite(lc)))
                if open_share > 0:
                    notes.append(
                        f"{style['label']} at phi {phi:g}, e {e:g}, Re_T0 {re:g} "
                        f"({'fraction' if rule_is_fraction else part['replicate_rule'].iloc[0]}"
                        f" rule): no L*_c over {open_share:.0%} of the table's rows (every "
                        "size stable or unstable by then)")
        if mark_t_star is not None and (here["t_star"] >= mark_t_star * 0.5).any():
            ax.axvline(mark_t_star, color="0.3", ls=":", lw=1.6)
        ax.set_title(f"phi = {phi:g}, e = {e:g}, Re_T0 = {re:g}", fontsize=9)
        ax.set_xlabel("observation time t*")
        ax.set_ylabel("L*_c")
        ax.grid(True, alpha=0.3)
    for idx in range(n, rows_n * cols):
        axes[idx // cols][idx % cols].set_visible(False)
    handles = [Line2D([], [], color=method_style(m)["color"], lw=1.6,
                      label=method_style(m)["label"]) for m in methods]
    handles += [Line2D([], [], color="k", lw=1.6, label="fraction rule (F = threshold)"),
                Patch(facecolor="0.6", alpha=0.3, label="its bootstrap interval"),
                Line2D([], [], color="k", lw=1.2, ls="--", label="paper's rule of the method"),
                Patch(facecolor="none", edgecolor="0.4", hatch="///", label="its bounds"),
                Line2D([], [], color="0.4", lw=0.9, ls=":",
                       label="known bound where no L*_c (all stable or unstable)"),
                Line2D([], [], color="0.3", ls=":", lw=1.6,
                       label=f"t* = {mark_t_star:g} (the paper's decision time)")]
    fig.legend(handles=handles, fontsize=7, loc="lower center", ncol=3,
               bbox_to_anchor=(0.5, 0.0))
    fig.tight_layout(rect=(0, 0.8 / (3.3 * rows_n + 1.0), 1, 1))

    drawn = table.drop(columns=["source"]).copy()
    drawn["source"] = table["source"]
    caption = _caption(table, methods, notes, mark_t_star)
    images = save_figure(fig, outs)
    data_file = write_csv(drawn, data_path(outs, data, ".csv"))
    return FigureResult(images=images, data=data_file, caption=caption, table=drawn, figure=fig)


def _caption(table: pd.DataFrame, methods: Sequence[str], notes: Sequence[str],
             mark: float) -> str:
    parts = ["The critical size L*_c against the time t* at which the runs are judged, a panel "
             "per condition. Solid: the fraction rule, L*_c where the Kaplan-Meier fraction of "
             "replicates clustered by t* crosses its threshold, shaded: its percentile bootstrap "
             "interval over replicates; dashed: the method's paper rule (DNS: any replicate, "
             "CFD-DEM: the replicate-mean ratio, KT-TFM: dphi_max above 1% and rising), hatched: "
             "its bounds (the largest stable and smallest unstable size). Each curve is a step "
             "function of t*; a band open at the top runs to the largest known bound; where a "
             "rule gives no L*_c (every size stable, or every size unstable, by t*), a thin "
             "dotted line marks the bound it does give (the largest size, or the smallest).",
             f"The dotted line marks t* = {mark:g}, where the paper judges every size; the "
             "curves show how much L*_c moves with that choice."]
    for method in methods:
        sub = table[table["method"] == method]
        parts.append(f"{method_style(method)['label']}: rules "
                     f"{', '.join(sorted(set(sub['replicate_rule'].astype(str))))}, t* up to "
                     f"{float(sub['t_star'].max()):g}.")
    parts += [n + "." for n in notes]
    return " ".join(parts)
