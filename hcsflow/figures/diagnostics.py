"""Diagnostics of one condition: the time series of every box size and replicate.

Panels, colours by ``L*``:

- ``T/T0`` against ``t*`` (semi-log): the replicate mean (thick) and each replicate (thin), with
  the HCSt closed form (:func:`hcsflow.kinetic.hcst.temperature_ratio`, dashed black);
- ``R1/R2`` and ``P1/P2`` (shell-sum spectra by default, :func:`hcsflow.spectra.mode_ratios`):
  the replicate mean **of the ratio** (line) and its min-max spread over the replicates (band),
  with the critical value 1 (the CFD-DEM criterion uses ``mean(R1)/mean(R2)`` instead, which the
  stability table reports);
- ``R1``, the first mode of the mass spectrum (replicate mean and min-max), with each
  replicate's exponential fit over its growth window (:mod:`hcsflow.criteria.growth`: after its
  ``t*_vv``; for the KT-TFM the window ending at ``t_end``), thin black, and the replicate-mean
  rate in the legend;
- ``dphi_max`` (where the runs hold it: the KT-TFM) with the 1% line.

The replicates of a size are put on the output times of the first one (linear interpolation,
exact when their times agree, which the runs of a study do), up to the end of the shortest.
"""

from __future__ import annotations

import os
import textwrap
import warnings
from collections.abc import Sequence
from typing import Any

import matplotlib as mpl
import numpy as np
import xarray as xr

from hcsflow._atomic import write_netcdf
from hcsflow.backends import BACKENDS
from hcsflow.criteria.growth import run_growth
from hcsflow.criteria.options import CriteriaOptions
from hcsflow.criteria.series import replicate_series
from hcsflow.figures._common import (
    FigureResult,
    check_outputs,
    data_path,
    method_style,
    plt,
    save_figure,
)
from hcsflow.kinetic import hcst
from hcsflow.output import check_variant, read_run
from hcsflow.provenance import software_versions
from hcsflow.spectra import mode_ratios

CONDITION: tuple[str, ...] = ("method", "phi", "restitution", "re_t0", "rho_star")
#: The series of the figure: name in the dataset -> label.
SERIES: dict[str, str] = {"T_ratio": "T/T0", "R1R2": "R1/R2", "P1P2": "P1/P2",
                          "R1": "R1", "dphi_max": "dphi_max"}
#: Per-member growth fits kept in the dataset (:func:`hcsflow.criteria.growth.run_growth`).
GROWTH: tuple[str, ...] = ("R1_rate", "R1_rate_se", "growth_t_start", "growth_t_stop",
                           "R1_fit_intercept", "R1_rate_theory")
DPHI_THRESHOLD = 0.01


def _hcst_options(attrs: dict[str, Any]) -> dict[str, Any]:
    """``k_form`` and ``eps_m`` of the run's settings (``<method>.k_form``), else the defaults."""
    out: dict[str, Any] = {}
    for key in ("k_form", "eps_m"):
        for name, value in attrs.items():
            if name == key or str(name).endswith("." + key):
                out[key] = str(value) if key == "k_form" else float(value)
                break
    return out


def _load(runs: Sequence[str | os.PathLike[str] | xr.Dataset]) -> list[xr.Dataset]:
    if isinstance(runs, (str, os.PathLike, xr.Dataset)):
        runs = [runs]
    if not runs:
        raise ValueError("no run files given")
    return [r if isinstance(r, xr.Dataset) else read_run(r) for r in runs]


def diagnostics_dataset(runs: Sequence[str | os.PathLike[str] | xr.Dataset],
                        spectrum: str = "sum", t_end: float | None = None,
                        growth_window: float = 50.0) -> xr.Dataset:
    """The numbers of :func:`diagnostics`: per size (``box_length``) and replicate (``member``)
    along ``t_star`` the series ``T_ratio``, ``R1R2``, ``P1P2``, ``R1`` (and ``dphi_max`` where
    present), their replicate ``*_mean``, ``*_min`` and ``*_max``, ``replicate`` (the run's
    number of each member), ``n_replicates``, the HCSt closed form ``T_hcst`` and per member
    the growth fit of ``R1`` (:data:`GROWTH`; window ``growth_window``, ``t_end`` the criteria's
    decision time, default the shortest run's end).

    ``runs``: run files (read with :func:`hcsflow.output.read_run`) or datasets, all of one
    condition. ValueError for runs of several conditions, a size with a replicate twice, or a
    spectrum variant the runs lack.
    """
    datasets = _load(runs)
    check_variant(datasets, spectrum)
    first = datasets[0].attrs
    conditions = {tuple(str(d.attrs[k]) if k == "method" else round(float(d.attrs[k]), 9)
                        for k in CONDITION) for d in datasets}
    if len(conditions) > 1:
        listed = "; ".join(", ".join(f"{k}={v}" for k, v in zip(CONDITION, c, strict=True))
                           for c in sorted(conditions))
        raise ValueError(f"the runs are of {len(conditions)} conditions ({listed}); the "
                         "diagnostics show one condition: pass the runs of one condition")
    has_dphi = any("dphi_max" in d for d in datasets)
    by_size: dict[float, list[xr.Dataset]] = {}
    for d in datasets:
        by_size.setdefault(float(d.attrs["box_length"]), []).append(d)
    sizes = sorted(by_size)
    method = str(first["method"])
    criterion = BACKENDS[method].criterion if method in BACKENDS else None
    decision = t_end if t_end is not None else min(float(d["t_star"].values[-1])
                                                   for d in datasets)
    opt = CriteriaOptions(t_end=decision, spectrum=spectrum, growth_window=growth_window)
    if criterion is not None:
        opt = opt.for_method(method, criterion)
    per_size = []
    for size in sizes:
        group = sorted(by_size[size], key=lambda d: int(d.attrs["replicate"]))
        ids = [int(d.attrs["replicate"]) for d in group]
        dup = sorted({i for i in ids if ids.count(i) > 1})
        if dup:
            raise ValueError(f"box_length = {size:g} has replicate(s) {dup} more than once")
        t_end = min(float(d["t_star"].values[-1]) for d in group)
        t0 = group[0]["t_star"].values
        t = t0[t0 <= t_end]
        series: dict[str, list[np.ndarray]] = {name: [] for name in SERIES}
        fits: dict[str, list[float]] = {name: [] for name in GROWTH}
        for d in group:
            td = d["t_star"].values
            ratios = mode_ratios(d, spectrum)
            with np.errstate(divide="ignore", invalid="ignore"):
                values = {"T_ratio": d["T_ratio"].values, "R1R2": ratios["R1/R2"].values,
                          "P1P2": ratios["P1/P2"].values,
                          "R1": d[opt.mass_variable].values[:, 0],
                          "dphi_max": (d["dphi_max"].values if "dphi_max" in d
                                       else np.full(td.size, np.nan))}
            growth = _growth(d, opt, criterion)
            for name in GROWTH:
                fits[name].append(float(growth.get(name, np.nan)))
            for name, v in values.items():
                same = td.size == t0.size and np.array_equal(td, t0)
                series[name].append(v[: t.size] if same else np.interp(t, td, v))
        coords = {"t_star": t, "member": np.arange(len(group))}
        ds = xr.Dataset(
            {name: (("member", "t_star"), np.vstack(vals)) for name, vals in series.items()},
            coords=coords)
        ds["replicate"] = ("member", np.asarray(ids))
        for name, vals in fits.items():
            ds[name] = ("member", np.asarray(vals, dtype=float))
        per_size.append(ds.expand_dims(box_length=[size]))
    out = xr.concat(per_size, dim="box_length", join="outer", fill_value=np.nan)
    out["replicate"] = out["replicate"].fillna(-1).astype(int)
    out["n_replicates"] = ("box_length", np.array([len(by_size[s]) for s in sizes]))
    if not has_dphi:
        out = out.drop_vars("dphi_max")
    for name in [n for n in SERIES if n in out]:
        with warnings.catch_warnings():  # all-NaN columns (beyond a size's last output)
            warnings.simplefilter("ignore", RuntimeWarning)
            out[f"{name}_mean"] = out[name].mean("member", skipna=True)
            out[f"{name}_min"] = out[name].min("member", skipna=True)
            out[f"{name}_max"] = out[name].max("member", skipna=True)
    t_all = out["t_star"].values
    hcst_options = _hcst_options(first)
    out["T_hcst"] = ("t_star", np.asarray(hcst.temperature_ratio(
        t_all, float(first["phi"]), float(first["restitution"]), float(first["re_t0"]),
        float(first["rho_star"]), **hcst_options), dtype=float))
    units = {"T_ratio": "1", "R1R2": "1", "P1P2": "1", "R1": "1", "dphi_max": "1",
             "R1_rate": "sqrt(T0)/d", "R1_rate_se": "sqrt(T0)/d", "R1_rate_theory": "sqrt(T0)/d",
             "growth_t_start": "d/sqrt(T0)", "growth_t_stop": "d/sqrt(T0)",
             "R1_fit_intercept": "1"}
    for name in list(out.data_vars):
        base = name.split("_mean")[0].split("_min")[0].split("_max")[0]
        out[name].attrs["units"] = units.get(base, "1")
    out["t_star"].attrs.update(units="d/sqrt(T0)", long_name="t*")
    out["box_length"].attrs.update(units="d", long_name="L*")
    out["T_hcst"].attrs["long_name"] = "HCSt closed form T/T0"
    out.attrs.update({k: (str(first[k]) if k == "method" else float(first[k]))
                      for k in CONDITION})
    out.attrs.update(growth_window=float(opt.growth_window), growth_t_end=float(opt.t_end))
    out.attrs.update(spectrum=spectrum, hcst_k_form=hcst_options.get("k_form", "mfix_exa"),
                     hcst_eps_m=hcst_options.get("eps_m", hcst.DEFAULT_EPS_M),
                     ratio_definition="replicate mean, min and max of the ratio of each "
                                      "replicate (not mean(R1)/mean(R2))",
                     **software_versions())
    return out


def _growth(run: xr.Dataset, opt: CriteriaOptions, criterion: Any) -> dict[str, Any]:
    """The run's growth fit (:func:`hcsflow.criteria.growth.run_growth`); none for an unknown
    method."""
    if criterion is None:
        return {}
    values = replicate_series(run, opt).evaluate(opt, strict_slope=False)
    return run_growth(run, values, opt, criterion.growth_anchor, criterion.theory_rate)


def diagnostics(
    runs: Sequence[str | os.PathLike[str] | xr.Dataset],
    outputs: Sequence[str | os.PathLike[str]],
    *,
    spectrum: str = "sum",
    data: str | os.PathLike[str] | None = None,
    t_end: float | None = None,
    growth_window: float = 50.0,
) -> FigureResult:
    """Diagnostics of one condition (module doc): every size and replicate of ``runs``.

    ``outputs``: image paths (.png, .svg, .pdf); ``data``: the netCDF of the plotted numbers
    (:func:`diagnostics_dataset`; default ``<first output stem>.nc``); ``t_end``,
    ``growth_window``: of the growth fits.
    """
    outs = check_outputs(outputs)
    ds = diagnostics_dataset(runs, spectrum, t_end=t_end, growth_window=growth_window)
    names = [n for n in SERIES if n in ds]
    n_panels = len(names)
    n_cols = 2
    n_rows = (n_panels + 1) // 2
    fig, axes = plt.subplots(n_rows, n_cols, figsize=(11.0, 3.6 * n_rows + 0.7), squeeze=False)
    sizes = ds["box_length"].values
    cmap = mpl.colormaps["viridis"]
    colours = [cmap(0.85 * i / max(len(sizes) - 1, 1)) for i in range(len(sizes))]
    t = ds["t_star"].values
    for k, name in enumerate(names):
        ax = axes.flat[k]
        for i, size in enumerate(sizes):
            colour = colours[i]
            sel = ds.isel(box_length=i)
            ok = np.isfinite(sel[f"{name}_mean"].values)
            if not ok.any():
                continue
            label = f"L* = {size:g} ({int(sel['n_replicates'])} rep.)"
            if name == "R1":
                _draw_fits(ax, sel, colour, label)
                continue
            if name == "T_ratio":
                for m in range(sel.sizes["member"]):
                    y = sel[name].values[m]
                    good = np.isfinite(y)
                    if good.any():
                        ax.plot(t[good], y[good], color=colour, lw=0.6, alpha=0.6)
                ax.plot(t[ok], sel[f"{name}_mean"].values[ok], color=colour, lw=1.8,
                        label=label)
            else:
                ax.fill_between(t[ok], sel[f"{name}_min"].values[ok],
                                sel[f"{name}_max"].values[ok], color=colour, alpha=0.2, lw=0)
                ax.plot(t[ok], sel[f"{name}_mean"].values[ok], color=colour, lw=1.5,
                        label=label)
        if name == "T_ratio":
            ax.plot(t, ds["T_hcst"].values, "k--", lw=1.2, label="HCSt closed form")
            ax.set_ylabel("T/T0")
        elif name == "R1":
            ax.set_ylabel("R1 (first mode of the mass spectrum)")
            ax.legend(fontsize=7, loc="best")
        elif name == "dphi_max":
            ax.axhline(DPHI_THRESHOLD, color="k", ls="--", lw=1.0, label="1% threshold")
            ax.set_ylabel("dphi_max = (max phi - min phi)/phi")
        else:
            ax.axhline(1.0, color="k", ls="--", lw=1.0, label="critical ratio 1")
            ax.set_ylabel(SERIES[name])
        ax.set_yscale("log")
        ax.set_xlabel("t*")
        ax.grid(True, which="both", alpha=0.3)
        spread = "" if name == "T_ratio" else ": replicate mean, band min-max"
        ax.set_title(SERIES[name] + (f" ({spectrum} spectra)" if name in ("R1R2", "P1P2")
                                     else "") + spread, fontsize=10)
    axes.flat[0].legend(fontsize=7.5, loc="best")
    label = method_style(ds.attrs["method"])["label"]
    condition = (f"{label}, phi = {ds.attrs['phi']:g}, e = {ds.attrs['restitution']:g}, "
                 f"Re_T0 = {ds.attrs['re_t0']:g}, rho* = {ds.attrs['rho_star']:g}")
    fig.suptitle(f"Diagnostics: {condition}", fontsize=11)
    fig.tight_layout()
    caption = (
        f"Diagnostics of {condition}, sizes L* = {', '.join(f'{s:g}' for s in sizes)} (colour). "
        "T/T0 against t*: replicate mean (thick), each replicate (thin) and the HCSt closed form "
        "(dashed). R1/R2 and P1/P2 of the " + spectrum + " spectra: the replicate mean of each "
        "replicate's ratio (line) and its min-max range over the replicates (band); dashed: "
        "the critical ratio 1. R1 (replicate mean and min-max) with each replicate's exponential "
        f"fit over {float(ds.attrs['growth_window']):g} t* (thin black: after the replicate's "
        "t*_vv; for the KT-TFM ending at t_end), the replicate-mean rate d ln R1/dt* in the "
        "legend."
        + (" dphi_max (replicate mean and range) with the 1% threshold (dashed)."
           if "dphi_max" in ds else ""))
    ds.attrs["caption"] = caption
    for ax in axes.flat[n_panels:]:
        ax.set_axis_off()
        ax.text(0.02, 0.95, textwrap.fill(caption, 70), va="top", ha="left", fontsize=8.5,
                transform=ax.transAxes)
    images = save_figure(fig, outs)
    target = data_path(outs, data, ".nc")
    write_netcdf(ds, target)
    return FigureResult(images=images, data=target, caption=caption, table=ds, figure=fig)


def _draw_fits(ax: Any, sel: xr.Dataset, colour: Any, label: str) -> None:
    """R1 of one size (mean and band) with each member's fitted exponential over its window."""
    t = sel["t_star"].values
    ok = np.isfinite(sel["R1_mean"].values)
    ax.fill_between(t[ok], sel["R1_min"].values[ok], sel["R1_max"].values[ok], color=colour,
                    alpha=0.2, lw=0)
    rates = sel["R1_rate"].values
    good = np.isfinite(rates)
    text = (f"{label}: rate {np.mean(rates[good]):.3g}" if good.any() else
            f"{label}: no fit")
    theory_rates = sel["R1_rate_theory"].values
    if np.isfinite(theory_rates).any():
        text += f" (theory {np.nanmean(theory_rates):.3g})"
    ax.plot(t[ok], sel["R1_mean"].values[ok], color=colour, lw=1.5, label=text)
    for m in np.nonzero(good)[0]:
        t0, t1 = float(sel["growth_t_start"].values[m]), float(sel["growth_t_stop"].values[m])
        tt = np.linspace(t0, t1, 20)
        ax.plot(tt, np.exp(sel["R1_fit_intercept"].values[m] + rates[m] * tt), color="k",
                lw=0.8, alpha=0.8)
