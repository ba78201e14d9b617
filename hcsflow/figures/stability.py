r"""The linear-theory critical sizes ``L*_c`` of the vortex and clustering instabilities of the
gas-solid HCSt (GTSH, :mod:`hcsflow.kinetic.linear_stability`) against phi, at ``t* = 0`` and at a
decision time (default 200, the paper's).

For every ``(phi, e, t*)``, :func:`hcsflow.kinetic.linear_stability.critical_sizes` at the HCSt
state
``theta_H(t*)``: ``L*_c = 2 pi/k_c`` (in ``d``), ``k_c`` the largest wavenumber at which the
largest scaled growth rate of the mode family is zero. Two limits are kept as they are, in the
table and on the figure:

- ``L*_c = inf``: every size up to ``2 pi/K_MIN`` is stable (no unstable band); drawn as an
  up-pointing triangle at the top of the panel;
- ``L*_c = 0``: every size down to ``2 pi/K_MAX = 0.5 d`` is unstable; drawn as a
  down-pointing triangle on the bottom axis.

Simulated critical sizes (optional): critical-size tables read and drawn as Figs. 1 and 2 draw
them (:func:`hcsflow.figures.critical_size.critical_size_rows`: points with error bars, arrows
for the bounds), the rows at this figure's ``Re_T0``, ``rho*`` and restitutions.

The table (:func:`linear_stability_dataset`) is an xarray Dataset with coords ``phi``,
``restitution``, ``t_star``, written as netCDF (``.nc``) or CSV (``.csv``, one row per
``(phi, restitution, t_star)``, the parameters in the caption) by the suffix of ``data``.
"""

from __future__ import annotations

import math
import os
import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import xarray as xr
from matplotlib.lines import Line2D

from hcsflow._atomic import atomic_path, write_netcdf
from hcsflow._checks import check_phi, check_positive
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
)
from hcsflow.figures.critical_size import (
    REQUIRED_COLUMNS,
    _draw_panel,
    _select,
    critical_size_rows,
)
from hcsflow.kinetic import gtsh, hcst, linear_stability
from hcsflow.provenance import software_versions

#: Default solids fractions: 0.05 to 0.5 in steps of 0.025 (including the paper's 0.1-0.3).
DEFAULT_PHIS: tuple[float, ...] = tuple(round(0.05 + 0.025 * i, 3) for i in range(19))
#: The paper's decision time ``t* = 200``.
DEFAULT_T_STAR = 200.0
#: Data-file formats, by suffix.
DATA_FORMATS: tuple[str, ...] = (".nc", ".csv")
#: Line style of each mode family; colour of each time (``t* = 0`` first).
FAMILY_STYLES: dict[str, dict[str, Any]] = {
    "clustering": {"ls": "-", "label": "clustering (longitudinal)", "filled": True,
                   "stable_y": 0.965, "unstable_y": 0.015},
    "vortex": {"ls": "--", "label": "vortex (transversal)", "filled": False,
               "stable_y": 0.925, "unstable_y": 0.055},
}
TIME_COLOURS: tuple[str, ...] = ("0.55", "k")


def _times(t_star: float) -> list[float]:
    t = float(t_star)
    if not (math.isfinite(t) and t >= 0.0):
        raise ValueError(f"t_star = {t_star!r} is out of range: must be finite and >= 0")
    return [0.0] if t == 0.0 else [0.0, t]


def linear_stability_dataset(
    phis: Sequence[float] = DEFAULT_PHIS,
    restitutions: Sequence[float] = (0.9, 0.8),
    *,
    t_star: float = DEFAULT_T_STAR,
    re_t0: float = 5.0,
    rho_star: float = 1000.0,
    gas: linear_stability.GasModel = "two_fluid",
    k_form: hcst.KForm = "mfix_exa",
    eps_m: float = hcst.DEFAULT_EPS_M,
) -> xr.Dataset:
    """``L*_c`` (vortex, clustering; in ``d``), ``k_c`` (``1/d``) and ``theta_H`` on the grid
    ``phi x restitution x t_star``, ``t_star = (0, t_star)`` (just 0 if ``t_star = 0``).

    ``inf``: every size stable; 0: every size down to ``2 pi/K_MAX`` unstable (module doc).
    ValueError for a phi outside (0, 1), a restitution outside (0, 1], ``t_star < 0``, a
    non-positive ``re_t0`` or ``rho_star``, an unknown ``gas``, or repeated grid values.
    """
    if gas not in linear_stability.GAS_MODELS:
        raise ValueError(f"gas = {gas!r} is not allowed: must be one of "
                         f"{linear_stability.GAS_MODELS}")
    ps = [float(p) for p in phis]
    es = [float(e) for e in restitutions]
    if not ps or not es:
        raise ValueError("give at least one phi and one restitution")
    check_phi(ps)
    check_positive("re_t0", re_t0)
    check_positive("rho_star", rho_star)
    for name, values in (("phi", ps), ("restitution", es)):
        if len(set(values)) != len(values):
            raise ValueError(f"{name} values repeat: {fmt_values(values)}")
    ts = _times(t_star)
    shape = (len(ps), len(es), len(ts))
    out = {name: np.empty(shape) for name in ("L_c_vortex", "L_c_clustering", "k_c_vortex",
                                              "k_c_clustering", "theta_hcst")}
    for j, e in enumerate(es):
        prm = gtsh.GtshParameters(e, float(rho_star), float(re_t0), eps_m=eps_m, k_form=k_form)
        for i, phi in enumerate(ps):
            for m, t in enumerate(ts):
                theta = float(linear_stability.hcst_theta(t, phi, prm))
                kc = linear_stability.critical_wavenumbers(phi, prm, theta=theta, gas=gas)
                out["L_c_vortex"][i, j, m] = kc.vortex_size
                out["L_c_clustering"][i, j, m] = kc.clustering_size
                out["k_c_vortex"][i, j, m] = kc.vortex
                out["k_c_clustering"][i, j, m] = kc.clustering
                out["theta_hcst"][i, j, m] = theta
    dims = ("phi", "restitution", "t_star")
    limits = (f"inf: every size up to 2 pi/K_MIN = {2 * math.pi / linear_stability.K_MIN:g} d "
              f"stable; 0: every size down to 2 pi/K_MAX = "
              f"{2 * math.pi / linear_stability.K_MAX:g} d unstable")
    data_vars = {
        "L_c_vortex": (dims, out["L_c_vortex"], {
            "long_name": "critical size of the vortex (transversal) modes, 2 pi/k_c",
            "units": "d", "limits": limits}),
        "L_c_clustering": (dims, out["L_c_clustering"], {
            "long_name": "critical size of the clustering (longitudinal) modes, 2 pi/k_c",
            "units": "d", "limits": limits}),
        "k_c_vortex": (dims, out["k_c_vortex"], {
            "long_name": "critical wavenumber of the vortex modes (upper edge of the unstable "
                         "band; 0: none, inf: unstable at K_MAX)", "units": "1/d"}),
        "k_c_clustering": (dims, out["k_c_clustering"], {
            "long_name": "critical wavenumber of the clustering modes", "units": "1/d"}),
        "theta_hcst": (dims, out["theta_hcst"], {
            "long_name": "HCSt temperature T/T0 at t*", "units": "1"}),
    }
    coords = {
        "phi": ("phi", np.asarray(ps), {"long_name": "solids fraction", "units": "1"}),
        "restitution": ("restitution", np.asarray(es),
                        {"long_name": "normal restitution coefficient e", "units": "1"}),
        "t_star": ("t_star", np.asarray(ts),
                   {"long_name": "HCSt time t sqrt(T0)/d", "units": "d/sqrt(T0)"}),
    }
    attrs: dict[str, Any] = {
        "title": "Linear-theory critical sizes of the gas-solid HCSt (GTSH)",
        "theory": "hcsflow.kinetic.linear_stability (docs/tfm_theory.md): scaled linear equations "
                  "about the HCSt at theta_H(t*), quasi-static eigenvalues; L*_c = 2 pi/k_c",
        "gas": str(gas), "re_t0": float(re_t0), "rho_star": float(rho_star),
        "k_form": str(k_form), "eps_m": float(eps_m),
        "neighbour_effect": "zero in the linearisation (quadratic in the slip)",
        "k_min": float(linear_stability.K_MIN), "k_max": float(linear_stability.K_MAX),
        "limits": limits, **software_versions(),
    }
    return xr.Dataset(data_vars, coords=coords, attrs=attrs)


def _write_data(ds: xr.Dataset, path: Path) -> Path:
    suffix = path.suffix.lower()
    if suffix == ".nc":
        return write_netcdf(ds, path)
    frame = ds.to_dataframe().reset_index()
    for name in ("gas", "re_t0", "rho_star", "k_form", "eps_m"):
        frame[name] = ds.attrs[name]
    with atomic_path(path) as tmp:
        frame.to_csv(tmp, index=False)
    return path


def _check_data(data: Path) -> Path:
    if data.suffix.lower() not in DATA_FORMATS:
        raise ValueError(f"data file {str(data)!r}: the suffix must be one of "
                         f"{list(DATA_FORMATS)} (netCDF or CSV), got {data.suffix or 'none'!r}")
    return data


def _simulated(summaries: Sequence[str | os.PathLike[str] | pd.DataFrame], re_t0: float,
               rho_star: float, restitutions: Sequence[float]) -> tuple[pd.DataFrame, int]:
    """The rows of the critical-size tables at this figure's condition, as Figs. 1-2 draw them,
    and the number of rows left out."""
    table = read_tables(summaries, REQUIRED_COLUMNS, "critical-size table")
    n_read = len(table)
    keep = matches(table["re_t0"], re_t0) & matches(table["rho_star"], rho_star)
    in_e = np.zeros(len(table), dtype=bool)
    for e in restitutions:
        in_e |= matches(table["restitution"], e)
    keep &= in_e
    if not keep.any():
        conditions = "; ".join(
            f"{r.method} e={r.restitution:g} Re_T0={r.re_t0:g} rho*={r.rho_star:g}"
            for r in table.drop_duplicates(["method", "restitution", "re_t0",
                                            "rho_star"]).itertuples())
        raise ValueError(f"no row of the critical-size tables is at Re_T0 = {re_t0:g}, "
                         f"rho* = {rho_star:g}, e in {{{fmt_values(restitutions)}}}; the tables "
                         f"hold {conditions}")
    table = _select(table[keep], rho_star)
    rows = critical_size_rows(table.reset_index(drop=True))
    rows["x_plot"] = np.nan
    return rows, n_read - len(rows)


def _draw_theory(ax: Any, ds: xr.Dataset, j: int) -> dict[str, int]:
    """Curves of ``L*_c`` against phi at each time, and the markers of the limits; returns the
    number of ``inf`` and 0 points drawn."""
    phi = ds["phi"].values
    counts = {"inf": 0, "zero": 0}
    for m, t in enumerate(ds["t_star"].values):
        colour = TIME_COLOURS[m % len(TIME_COLOURS)] if len(ds["t_star"]) > 1 else "k"
        for family, style in FAMILY_STYLES.items():
            y = ds[f"L_c_{family}"].values[:, j, m]
            finite = np.isfinite(y) & (y > 0.0)
            ax.plot(phi, np.where(finite, y, np.nan), ls=style["ls"], color=colour, lw=1.6,
                    marker="." if finite.sum() < 2 else None,
                    gid=f"theory:{family}:t={t:g}")
            mfc = colour if style["filled"] else "white"
            # at fixed heights in axes units (x in data), one row per family and limit
            for name, where, marker in (("all_stable", np.isinf(y), "^"),
                                        ("all_unstable", y == 0.0, "v")):
                if not where.any():
                    continue
                height = style["stable_y" if name == "all_stable" else "unstable_y"]
                ax.plot(phi[where], np.full(int(where.sum()), height), ls="none",
                        marker=marker, ms=6.5, mfc=mfc, color=colour, clip_on=False,
                        transform=ax.get_xaxis_transform(), gid=f"theory:{family}:t={t:g}:{name}")
                counts["inf" if name == "all_stable" else "zero"] += int(where.sum())
    return counts


def linear_stability_figure(
    outputs: Sequence[str | os.PathLike[str]] | str | os.PathLike[str],
    *,
    phis: Sequence[float] = DEFAULT_PHIS,
    restitutions: Sequence[float] = (0.9, 0.8),
    t_star: float = DEFAULT_T_STAR,
    re_t0: float = 5.0,
    rho_star: float = 1000.0,
    gas: linear_stability.GasModel = "two_fluid",
    summaries: Sequence[str | os.PathLike[str] | pd.DataFrame] | None = None,
    data: str | os.PathLike[str] | None = None,
) -> FigureResult:
    """Linear-theory ``L*_c`` (vortex dashed, clustering solid) against phi at ``t* = 0`` (grey)
    and ``t_star`` (black), one panel per restitution (left to right), at ``Re_T0 = re_t0``,
    ``rho* = rho_star`` (module doc); optionally the simulated ``L*_c`` of critical-size tables
    ``summaries`` (CSV paths or DataFrames; rows of other ``Re_T0``, ``rho*`` or restitutions
    are left out).

    ``outputs``: image paths (.png, .svg, .pdf). ``data``: the table
    (:func:`linear_stability_dataset`), netCDF (``.nc``) or CSV (``.csv``) by its suffix;
    default ``<first output stem>.nc`` beside it. ValueError for a bad argument (its name and
    range in the message), FileNotFoundError for a missing table.
    """
    outs = check_outputs(outputs)
    target = _check_data(data_path(outs, data, ".nc"))
    es = [float(e) for e in restitutions]
    ds = linear_stability_dataset(phis, es, t_star=t_star, re_t0=re_t0, rho_star=rho_star,
                                  gas=gas)
    rows, n_ignored = (_simulated(summaries, re_t0, rho_star, es) if summaries is not None
                       else (None, 0))

    n_e = len(es)
    fig, axes = plt.subplots(1, n_e, figsize=(4.8 * n_e, 4.3), sharey=True, squeeze=False)
    phi = ds["phi"].values
    xs = np.concatenate([phi, rows["phi"].to_numpy(float) if rows is not None else []])
    span = float(np.ptp(xs)) if np.ptp(xs) > 0 else 0.1
    methods: list[str] = []
    if rows is not None:
        known = [m for m in METHOD_STYLES if m in set(rows["method"])]
        methods = known + sorted(set(rows["method"]) - set(known))
    counts = {"inf": 0, "zero": 0}
    tops: list[float] = []
    for j, e in enumerate(es):
        ax = axes[0, j]
        for key, value in _draw_theory(ax, ds, j).items():
            counts[key] += value
        if rows is not None:
            mask = matches(rows["restitution"], e)
            panel = rows.loc[mask].copy()
            _draw_panel(ax, panel, "phi", 0.02 * span, methods)
            rows.loc[mask, "x_plot"] = panel["x_plot"]
            part = panel.loc[panel["drawn"], ["y", "bar_upper"]].to_numpy(float)
            tops.extend(part[np.isfinite(part)].tolist())
        ax.set_title(f"e = {e:g}, Re_T0 = {re_t0:g}, rho* = {rho_star:g}", fontsize=10)
        ax.set_xlabel("solids fraction phi")
        ax.grid(True, alpha=0.3)
        ax.set_xlim(float(xs.min()) - 0.05 * span, float(xs.max()) + 0.05 * span)
    axes[0, 0].set_ylabel("critical size L*_c = L_c/d")
    sizes = np.concatenate([ds["L_c_vortex"].values.ravel(), ds["L_c_clustering"].values.ravel()])
    tops.extend(sizes[np.isfinite(sizes)].tolist())
    top = max([v for v in tops if v > 0.0] or [1.0])
    axes[0, 0].set_ylim(0.0, 1.12 * top)

    times = ds["t_star"].values
    handles = [Line2D([], [], color="k", ls=s["ls"], label=s["label"])
               for s in FAMILY_STYLES.values()]
    handles += [Line2D([], [], color=TIME_COLOURS[m % 2] if len(times) > 1 else "k", lw=3,
                       label=f"t* = {t:g}") for m, t in enumerate(times)]
    if counts["inf"]:
        handles.append(Line2D([], [], marker="^", color="k", ls="none",
                              label="every size stable, L*_c = inf (top)"))
    if counts["zero"]:
        handles.append(Line2D([], [], marker="v", color="k", ls="none",
                              label="every size unstable, L*_c = 0 (bottom)"))
    if counts["inf"] or counts["zero"]:
        handles.append(Line2D([], [], marker="v", color="k", mfc="white", ls="none",
                              label="  open: vortex, filled: clustering"))
    handles += [Line2D([], [], marker=method_style(m)["marker"], color=method_style(m)["color"],
                       ls="none", label=method_style(m)["label"] + " (simulated)")
                for m in methods]
    axes[0, -1].legend(handles=handles, fontsize=7.5, loc="upper right", framealpha=0.85)
    title = (f"Linear theory (GTSH, gas {gas}): critical sizes against phi at t* = "
             f"{fmt_values(times)}, Re_T0 = {re_t0:g}, rho* = {rho_star:g}, "
             f"e = {fmt_values(es)} (left to right)")
    fig.suptitle("\n".join(textwrap.wrap(title, int(fig.get_figwidth() * 14))), fontsize=10)
    fig.tight_layout()

    caption = _caption(title, ds, counts, rows, methods, n_ignored)
    ds.attrs["caption"] = caption
    images = save_figure(fig, outs)
    _write_data(ds, target)
    return FigureResult(images=images, data=target, caption=caption, table=ds, figure=fig)


def _caption(title: str, ds: xr.Dataset, counts: dict[str, int], rows: pd.DataFrame | None,
             methods: Sequence[str], n_ignored: int) -> str:
    parts = [
        title + ".",
        "Lines: L*_c = 2 pi/k_c of the linearised GTSH two-fluid equations about the HCSt at "
        "theta_H(t*), k_c the upper edge of the band of positive scaled growth rates; solid: "
        "clustering (longitudinal), dashed: vortex (transversal)"
        + ("; grey t* = 0, black the later time." if ds.sizes["t_star"] > 1 else "."),
    ]
    if counts["inf"]:
        parts.append(f"Up triangles at the top ({counts['inf']}): every size up to "
                     f"{2 * math.pi / linear_stability.K_MIN:g} d stable, L*_c = inf.")
    if counts["zero"]:
        parts.append(f"Down triangles at the bottom ({counts['zero']}): every size down to "
                     f"{2 * math.pi / linear_stability.K_MAX:g} d unstable, L*_c = 0.")
    if counts["inf"] or counts["zero"]:
        parts.append("Triangles: open for the vortex, filled for the clustering modes.")
    if rows is not None:
        for method in methods:
            sub = rows[rows["method"] == method]
            style = method_style(method)
            parts.append(f"{style['label']} ({style['shape']}, {int(sub['drawn'].sum())} "
                         "condition(s)): simulated L*_c with the error bars and arrows of "
                         "Figs. 1-2.")
        if n_ignored:
            parts.append(f"{n_ignored} table row(s) of other conditions are not shown.")
    return " ".join(parts)
