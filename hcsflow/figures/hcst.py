"""Figures of the study, drawn with matplotlib (Agg backend, no display needed)."""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from hcsflow._atomic import atomic_path  # noqa: E402
from hcsflow.kinetic import hcst  # noqa: E402
from hcsflow.provenance import software_versions  # noqa: E402


def hcst_dataset(
    phi: Sequence[float],
    restitution: Sequence[float],
    re_t0: Sequence[float],
    t_end: float = 1000.0,
    n_times: int = 400,
    rho_star: float = 1000.0,
    k_form: hcst.KForm = "mfix_exa",
    eps_m: float = hcst.DEFAULT_EPS_M,
) -> xr.Dataset:
    """HCSt temperature ``T/T0`` against ``t*`` for every (phi, restitution, re_t0), closed form.

    Also ``t_inf`` (frozen time) per condition. Times are log-spaced from 0.1 to ``t_end``,
    with ``t* = 0`` first.
    """
    t = np.concatenate([[0.0], np.geomspace(0.1, t_end, n_times - 1)])
    dims = ("phi", "restitution", "re_t0")
    y = np.empty((len(phi), len(restitution), len(re_t0), t.size))
    t_inf = np.empty(y.shape[:3])
    for (i, p), (j, e), (k, r) in itertools.product(
        enumerate(phi), enumerate(restitution), enumerate(re_t0)
    ):
        y[i, j, k] = hcst.temperature_ratio(t, p, e, r, rho_star, k_form, eps_m)
        t_inf[i, j, k] = hcst.frozen_time(p, e, r, rho_star, k_form, eps_m)
    return xr.Dataset(
        {
            "T_ratio": ((*dims, "t_star"), y, {"long_name": "HCSt temperature T/T0",
                                               "units": "1"}),
            "t_inf": (dims, t_inf, {"long_name": "frozen time t*_inf", "units": "d/sqrt(T0)"}),
        },
        coords={
            "phi": ("phi", np.asarray(phi, float), {"units": "1"}),
            "restitution": ("restitution", np.asarray(restitution, float), {"units": "1"}),
            "re_t0": ("re_t0", np.asarray(re_t0, float), {"units": "1"}),
            "t_star": ("t_star", t, {"long_name": "t sqrt(T0)/d", "units": "d/sqrt(T0)"}),
        },
        attrs={"title": "HCSt closed form y(t*) = [exp(B t*/2)(1 + A/B) - A/B]^-2",
               "rho_star": float(rho_star), "k_form": str(k_form), "eps_m": float(eps_m),
               **software_versions()},
    )


def plot_hcst(ds: xr.Dataset, outputs: Sequence[str | Path]) -> None:
    """T/T0 against t* (log-log), one panel per restitution, colour by phi, line style by Re_T0.

    The frozen time of each condition is marked by a dot. Each path in ``outputs`` is written
    atomically in the format of its suffix (png, svg, pdf).
    """
    n_e = ds.sizes["restitution"]
    fig, axes = plt.subplots(1, n_e, figsize=(5.2 * n_e, 4.2), sharey=True, squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    styles = ["-", "--", ":", "-."]
    t = ds["t_star"].values[1:]
    for j, e in enumerate(ds["restitution"].values):
        ax = axes[0, j]
        for i, p in enumerate(ds["phi"].values):
            for k, r in enumerate(ds["re_t0"].values):
                y = ds["T_ratio"].values[i, j, k, 1:]
                ax.loglog(t, y, color=colours[i % len(colours)], ls=styles[k % len(styles)],
                          label=f"phi={p:g}, Re_T0={r:g}")
                ti = float(ds["t_inf"].values[i, j, k])
                if 0.0 < ti <= t[-1]:
                    yi = float(np.interp(np.log(ti), np.log(t), np.log(y)))
                    ax.plot(ti, np.exp(yi), "o", color=colours[i % len(colours)], ms=4)
        ax.set_ylim(1e-8, 2.0)
        ax.set_title(f"e = {e:g}, rho* = {ds.attrs['rho_star']:g}")
        ax.set_xlabel("t*")
        ax.grid(True, which="both", alpha=0.3)
    axes[0, 0].set_ylabel("T / T0 (HCSt)")
    axes[0, -1].legend(fontsize=7, ncol=1, loc="lower left")
    fig.suptitle("Gas-solid HCSt cooling (dots: frozen time t*_inf)", fontsize=10)
    fig.tight_layout()
    for out in outputs:
        out = Path(out)
        with atomic_path(out) as tmp:
            fig.savefig(tmp, format=out.suffix.lstrip("."), dpi=150)
    plt.close(fig)
