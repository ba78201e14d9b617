"""The diagnostics figure on runs with known mode ratios, dphi_max and temperatures."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from hcsflow.cli import main
from hcsflow.figures.diagnostics import diagnostics
from hcsflow.kinetic import hcst
from hcsflow.output import write_run
from tests.figures.synthetic import make_run

T = np.linspace(0.0, 20.0, 41)


def ratio(size: float, rep: int) -> np.ndarray:
    return 0.2 + 0.01 * size * (1.0 + 0.1 * rep) + 0.02 * T


@pytest.fixture()
def particle_runs(tmp_path):
    paths = []
    for size in (6.0, 10.0):
        for rep in range(3):
            run = make_run("cfd_dem", size, rep, t=T, ratio_c=ratio(size, rep),
                           ratio_vv=0.5 * ratio(size, rep))
            paths.append(write_run(run, tmp_path / f"L{size:g}" / f"rep{rep}.nc"))
    return paths


def test_particle_runs(particle_runs, tmp_path):
    result = diagnostics(particle_runs, [tmp_path / "d.png", tmp_path / "d.svg"])
    for path in result.images:
        assert path.stat().st_size > 10000
    assert result.data == tmp_path / "d.nc"
    with xr.open_dataset(result.data) as ds:
        ds = ds.load()
    assert list(ds["box_length"].values) == [6.0, 10.0]
    assert list(ds["n_replicates"].values) == [3, 3]
    assert "dphi_max" not in ds
    for i, size in enumerate((6.0, 10.0)):
        per_rep = np.stack([ratio(size, r) for r in range(3)])
        np.testing.assert_allclose(ds["R1R2"].values[i], per_rep, rtol=1e-12)
        np.testing.assert_allclose(ds["R1R2_mean"].values[i], per_rep.mean(0), rtol=1e-12)
        np.testing.assert_allclose(ds["R1R2_min"].values[i], per_rep[0], rtol=1e-12)
        np.testing.assert_allclose(ds["R1R2_max"].values[i], per_rep[2], rtol=1e-12)
        np.testing.assert_allclose(ds["P1P2_mean"].values[i], 0.5 * per_rep.mean(0),
                                   rtol=1e-12)
        temps = np.stack([np.exp(-T / (50.0 + r)) for r in range(3)])
        np.testing.assert_allclose(ds["T_ratio_mean"].values[i], temps.mean(0), rtol=1e-12)
    np.testing.assert_allclose(ds["T_hcst"].values, hcst.temperature_ratio(T, 0.2, 0.9, 5.0),
                               rtol=1e-12)

    axes = [ax for ax in result.figure.axes if ax.get_visible() and ax.lines]
    assert len(axes) == 4  # T/T0, R1/R2, P1/P2, R1; no dphi_max
    # no P1/P2 crossing in these runs: no growth window
    assert np.isnan(ds["R1_rate"].values).all()
    t_ax, r_ax = axes[0], axes[1]
    labels = [line.get_label() for line in t_ax.get_lines()]
    assert "HCSt closed form" in labels and "L* = 10 (3 rep.)" in labels
    assert len(t_ax.get_lines()) == 2 * 3 + 2 + 1  # thin replicates, 2 means, HCSt
    mean_10 = next(ln for ln in r_ax.get_lines() if ln.get_label() == "L* = 10 (3 rep.)")
    np.testing.assert_allclose(mean_10.get_ydata(),
                               np.mean([ratio(10.0, r) for r in range(3)], axis=0), rtol=1e-12)
    assert any(np.all(np.asarray(ln.get_ydata()) == 1.0) for ln in r_ax.get_lines())  # line 1
    assert "min-max" in result.caption


def test_tfm_runs_show_dphi_max(tmp_path):
    runs = [make_run("tfm", size, 0, t=T, ratio_c=np.full(T.size, 3.0),
                     ratio_vv=np.full(T.size, 2.0), dphi=0.005 + 0.001 * size * T / 20.0)
            for size in (8.0, 12.0)]
    result = diagnostics(runs, [tmp_path / "tfm.png"], data=tmp_path / "numbers.nc")
    ds = result.table
    assert "dphi_max_mean" in ds
    np.testing.assert_allclose(ds["dphi_max_mean"].sel(box_length=12.0).values,
                               0.005 + 0.012 * T / 20.0, rtol=1e-12)
    axes = [ax for ax in result.figure.axes if ax.get_visible() and ax.lines]
    assert len(axes) == 5
    # the 1% line
    assert any(np.all(np.asarray(ln.get_ydata()) == 0.01) for ln in axes[4].get_lines())
    assert (tmp_path / "numbers.nc").is_file()


def test_growth_fits_are_drawn(tmp_path):
    """R1 = 0.2 exp(0.05 t*) (mass modes 2, 3 grow alike) and P1/P2 crossing 1 at t* 5: each
    replicate's fit over 10 t* from its t*_vv gives 0.05 and is drawn over that window."""
    runs = []
    for rep in range(2):
        run = make_run("cfd_dem", 8.0, rep, t=T, ratio_c=np.full(T.size, 0.3),
                       ratio_vv=0.8 + 0.04 * T)
        for name in [n for n in run.data_vars if n.startswith("R")]:
            run[name] = (run[name].dims, run[name].values * np.exp(0.05 * T)[:, None],
                         run[name].attrs)
        runs.append(run)
    result = diagnostics(runs, [tmp_path / "g.png"], growth_window=10.0)
    ds = result.table
    np.testing.assert_allclose(ds["R1_rate"].values, 0.05, rtol=1e-9)
    np.testing.assert_allclose(ds["growth_t_start"].values, 5.0, rtol=1e-12)
    np.testing.assert_allclose(ds["growth_t_stop"].values, 15.0, rtol=1e-12)
    r1_axis = next(ax for ax in result.figure.axes if ax.get_title().startswith("R1:"))
    fits = [ln for ln in r1_axis.get_lines() if ln.get_color() == "k"]
    assert len(fits) == 2 and fits[0].get_xdata()[0] == 5.0
    assert "rate 0.05" in r1_axis.get_lines()[0].get_label()


def test_mixed_conditions_are_refused(tmp_path):
    a = make_run("cfd_dem", 6.0, 0, t=T, ratio_c=ratio(6, 0), ratio_vv=ratio(6, 0))
    b = make_run("cfd_dem", 6.0, 1, t=T, ratio_c=ratio(6, 0), ratio_vv=ratio(6, 0), phi=0.3)
    with pytest.raises(ValueError, match="2 conditions"):
        diagnostics([a, b], [tmp_path / "x.png"])
    with pytest.raises(ValueError, match="more than once"):
        diagnostics([a, a], [tmp_path / "x.png"])


def test_command_line(particle_runs, tmp_path, capsys):
    assert main(["figure", "diagnostics", "--runs", *map(str, particle_runs),
                 "--out", str(tmp_path / "c.png")]) == 0
    assert (tmp_path / "c.nc").is_file()
    bad = tmp_path / "bad.nc"
    bad.write_text("not netCDF")
    capsys.readouterr()
    assert main(["figure", "diagnostics", "--runs", str(bad), "--out",
                 str(tmp_path / "c.png")]) == 2
    assert "bad.nc" in capsys.readouterr().err
