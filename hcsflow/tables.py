"""Tables of the study: Table 1 (frozen times of the HCSt) against the paper's printed values."""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
import pandas as pd
import xarray as xr
from scipy.optimize import brentq

from hcsflow import paper
from hcsflow.kinetic import hcst
from hcsflow.provenance import software_versions

AGREEMENT_TOLERANCE = 0.005
"""Relative difference under which a Table 1 entry is said to agree with the paper (0.5%)."""


def _implied_re_t0(phi: float, restitution: float, t_printed: float, rho_star: float,
                   k_form: hcst.KForm, eps_m: float) -> float:
    """The Re_T0 at which the model's t*_inf equals the printed value (a diagnostic, not a fit).

    NaN when no Re_T0 in (Re_Tinf, 1e4] gives it.
    """
    re_inf = hcst.frozen_reynolds(phi, rho_star)

    def gap(re: float) -> float:
        return hcst.frozen_time(phi, restitution, re, rho_star, k_form, eps_m) - t_printed

    lo, hi = re_inf * (1.0 + 1e-9), 1.0e4
    if gap(lo) * gap(hi) > 0.0:
        return float("nan")
    return float(brentq(gap, lo, hi, xtol=1e-10, rtol=1e-12))


def table1_dataset(
    phi: Sequence[float] = (0.1, 0.2, 0.3),
    restitution: Sequence[float] = (0.9, 0.8),
    re_t0: Sequence[float] = (5.0, 10.0, 30.0),
    rho_star: float = 1000.0,
    k_form: hcst.KForm = "mfix_exa",
    eps_m: float = hcst.DEFAULT_EPS_M,
) -> xr.Dataset:
    """Frozen times ``t*_inf`` of the HCSt on the grid (phi, restitution, re_t0), with the paper's.

    Variables: ``t_inf`` (computed at the stated Re_T0, never fitted), ``t_inf_paper`` (printed,
    NaN where the paper has none), ``rel_diff = (t_inf - t_inf_paper)/t_inf_paper``,
    ``re_t_inf`` (``Re_Tinf``), ``re_t0_implied`` (the Re_T0 at which the model would give the
    printed value; a diagnostic of where the paper's columns differ).
    """
    shape = (len(phi), len(restitution), len(re_t0))
    t_inf = np.empty(shape)
    t_paper = np.full(shape, np.nan)
    re_inf = np.empty(shape)
    implied = np.full(shape, np.nan)
    for (i, p), (j, e), (k, r) in itertools.product(
        enumerate(phi), enumerate(restitution), enumerate(re_t0)
    ):
        t_inf[i, j, k] = hcst.frozen_time(p, e, r, rho_star, k_form, eps_m)
        re_inf[i, j, k] = hcst.frozen_reynolds(p, rho_star)
        printed = paper.table1_value(p, e, r)
        if printed is not None:
            t_paper[i, j, k] = printed
            implied[i, j, k] = _implied_re_t0(p, e, printed, rho_star, k_form, eps_m)
    dims = ("phi", "restitution", "re_t0")
    ds = xr.Dataset(
        {
            "t_inf": (dims, t_inf, {"long_name": "frozen time t*_inf from the HCSt",
                                    "units": "d/sqrt(T0)"}),
            "t_inf_paper": (dims, t_paper, {"long_name": "t*_inf printed in the paper's Table 1",
                                            "units": "d/sqrt(T0)"}),
            "rel_diff": (dims, (t_inf - t_paper) / t_paper,
                         {"long_name": "(t_inf - t_inf_paper)/t_inf_paper", "units": "1"}),
            "re_t_inf": (dims, re_inf, {"long_name": "frozen Reynolds number Re_Tinf",
                                        "units": "1"}),
            "re_t0_implied": (dims, implied, {
                "long_name": "Re_T0 at which the model gives the printed t*_inf (diagnostic)",
                "units": "1"}),
        },
        coords={
            "phi": ("phi", np.asarray(phi, float), {"long_name": "solids fraction", "units": "1"}),
            "restitution": ("restitution", np.asarray(restitution, float),
                            {"long_name": "normal restitution coefficient e", "units": "1"}),
            "re_t0": ("re_t0", np.asarray(re_t0, float),
                      {"long_name": "initial thermal Reynolds number", "units": "1"}),
        },
        attrs={
            "title": "Table 1: frozen times t*_inf approximated from the HCSt",
            "rho_star": float(rho_star),
            "k_form": str(k_form),
            "eps_m": float(eps_m),
            "agreement_tolerance": AGREEMENT_TOLERANCE,
            "equation": "t*_inf = (2/B) ln[(Re_T0/Re_Tinf + A/B)/(1 + A/B)], "
                        "Re_Tinf = 3 F*/(2 phi chi rho*)",
            **software_versions(),
        },
    )
    return ds


def _note(row: pd.Series) -> str:
    key = (row.phi, row.restitution, row.re_t0)
    if np.isnan(row.t_inf_paper):
        return "no printed value"
    parts = []
    if abs(row.rel_diff) <= AGREEMENT_TOLERANCE:
        parts.append(f"agrees within {AGREEMENT_TOLERANCE:.1%}")
    else:
        parts.append(f"differs by {row.rel_diff:+.1%}")
        if np.isfinite(row.re_t0_implied):
            parts.append(f"the printed value matches the model at Re_T0 = {row.re_t0_implied:.2f}")
    for (p, e, r), text in paper.TABLE1_SUSPECTED_TYPOS.items():
        if np.allclose(key, (p, e, r)):
            parts.append(text)
    return "; ".join(parts)


def table1_frame(ds: xr.Dataset) -> pd.DataFrame:
    """Tidy Table 1: one row per condition, with a plain-words ``note`` on agreement."""
    df = ds.to_dataframe().reset_index()
    df = df[["phi", "restitution", "re_t0", "t_inf", "t_inf_paper", "rel_diff", "re_t_inf",
             "re_t0_implied"]]
    df = df.sort_values(["restitution", "phi", "re_t0"], ascending=[False, True, True])
    df["note"] = df.apply(_note, axis=1)
    return df.reset_index(drop=True)


def table1_summary(df: pd.DataFrame) -> str:
    """A few sentences on where Table 1 agrees with the paper and where it does not."""
    lines = []
    for re, grp in df.groupby("re_t0"):
        rel = grp["rel_diff"].dropna()
        if rel.empty:
            continue
        ok = bool((rel.abs() <= AGREEMENT_TOLERANCE).all())
        lines.append(
            f"Re_T0 = {re:g}: {'agrees with' if ok else 'differs from'} the paper "
            f"(relative difference {rel.min():+.1%} to {rel.max():+.1%} over {len(rel)} entries)."
        )
    for (p, e, r), text in paper.TABLE1_SUSPECTED_TYPOS.items():
        lines.append(f"phi = {p:g}, e = {e:g}, Re_T0 = {r:g}: {text}.")
    return "\n".join(lines)
