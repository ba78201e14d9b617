"""The linear-theory critical-size figure: its table is :func:`critical_sizes`, ``inf`` and 0 are
kept and marked, simulated points are those of the critical-size tables, bad arguments are
refused with the argument's name."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from matplotlib.container import ErrorbarContainer
from matplotlib.text import Annotation

from hcsflow.cli import build_parser, main
from hcsflow.figures import linear_stability_figure
from hcsflow.figures.stability import linear_stability_dataset
from hcsflow.kinetic import gtsh
from hcsflow.kinetic import linear_stability as ls
from tests.figures.synthetic import frame, summary_row

PHIS = (0.1, 0.2, 0.3)
ES = (0.9, 0.8)


@pytest.fixture(scope="module")
def drawn(tmp_path_factory):
    """The figure at the paper's conditions on a small grid, with two critical-size tables."""
    tmp = tmp_path_factory.mktemp("stability")
    dns = frame([
        summary_row("dns", 0.1, 0.9, 5.0, status="bracketed", L_c=24.0, lower=20.0, upper=28.0),
        summary_row("dns", 0.2, 0.9, 10.0, status="bracketed", L_c=30.0, lower=26.0,
                    upper=34.0),  # another Re_T0: left out
    ])
    tfm = frame([
        summary_row("tfm", 0.2, 0.9, 5.0, status="all_stable", lower=12.0),
        summary_row("tfm", 0.3, 0.8, 5.0, status="all_unstable", upper=6.0),
    ])
    tables = [tmp / "dns_critical_size.csv", tmp / "tfm_critical_size.csv"]
    dns.to_csv(tables[0], index=False)
    tfm.to_csv(tables[1], index=False)
    result = linear_stability_figure([tmp / "lin.png", tmp / "lin.svg"], phis=PHIS,
                                     restitutions=ES, summaries=tables)
    return result


def test_table_is_critical_sizes_with_units_and_parameters(drawn):
    ds = drawn.table
    assert list(ds["t_star"].values) == [0.0, 200.0]
    assert ds["L_c_vortex"].dims == ("phi", "restitution", "t_star")
    for e in ES:
        prm = gtsh.GtshParameters(e, 1000.0, 5.0)
        for phi in PHIS:
            for t in (0.0, 200.0):
                vortex, clustering = ls.critical_sizes(phi, prm, t_star=t)
                cell = ds.sel(phi=phi, restitution=e, t_star=t)
                assert float(cell["L_c_vortex"]) == pytest.approx(vortex, rel=1e-12)
                assert float(cell["L_c_clustering"]) == pytest.approx(clustering, rel=1e-12)
                assert float(cell["theta_hcst"]) == pytest.approx(
                    float(ls.hcst_theta(t, phi, prm)), rel=1e-12)
    # every size unstable at t* = 200 (measured): phi 0.3 at e 0.9, phi 0.2 and 0.3 at e 0.8
    zero = ds["L_c_clustering"].sel(t_star=200.0).values == 0.0
    assert zero.tolist() == [[False, False], [False, True], [True, True]]
    assert ds["L_c_vortex"].attrs["units"] == "d" and ds["k_c_vortex"].attrs["units"] == "1/d"
    assert ds["t_star"].attrs["units"] == "d/sqrt(T0)"
    assert (ds.attrs["re_t0"], ds.attrs["rho_star"], ds.attrs["gas"]) == (5.0, 1000.0,
                                                                        "two_fluid")
    for name in ("k_form", "eps_m", "k_min", "k_max", "limits", "caption"):
        assert name in ds.attrs
    # the netCDF written is the table
    assert drawn.data.suffix == ".nc"
    with xr.open_dataset(drawn.data) as back:
        np.testing.assert_array_equal(back["L_c_clustering"].values, ds["L_c_clustering"].values)


def test_files_and_marks(drawn):
    for path in drawn.images:
        assert path.is_file() and path.stat().st_size > 5000, path
    png = next(p for p in drawn.images if p.suffix == ".png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    svg = next(p for p in drawn.images if p.suffix == ".svg")
    assert "<svg" in svg.read_text()[:2000]
    ds = drawn.table
    for j, ax in enumerate(drawn.figure.axes[:2]):
        lines = {line.get_gid(): line for line in ax.get_lines() if line.get_gid()}
        for family in ("vortex", "clustering"):
            for t in (0.0, 200.0):
                y = ds[f"L_c_{family}"].sel(t_star=t).values[:, j]
                curve = lines[f"theory:{family}:t={t:g}"].get_ydata()
                ok = np.isfinite(y) & (y > 0)
                np.testing.assert_array_equal(np.asarray(curve)[ok], y[ok])
                assert np.isnan(np.asarray(curve, dtype=float)[~ok]).all()
                marks = lines.get(f"theory:{family}:t={t:g}:all_unstable")
                x_zero = ds["phi"].values[y == 0.0]
                if x_zero.size:
                    np.testing.assert_array_equal(marks.get_xdata(), x_zero)
                else:
                    assert marks is None
    assert "every size down to 0.5 d unstable, L*_c = 0" in drawn.caption


def test_simulated_points_are_the_tables(drawn):
    left, right = drawn.figure.axes[:2]
    bars = {}
    for c in left.containers:
        assert isinstance(c, ErrorbarContainer)
        line, _caps, (segments,) = c.lines
        bars[line.get_gid()] = [(x, y, s[0][1], s[1][1]) for (x, y), s in
                                zip(line.get_xydata(), segments.get_segments(), strict=True)]
    (x, y, lo, hi), = bars["dns:value"]
    assert (y, lo, hi) == (24.0, 20.0, 28.0) and x == pytest.approx(0.1, abs=0.01)

    def arrows(ax):
        return {t.get_gid(): t.xy for t in ax.texts if isinstance(t, Annotation)}

    assert arrows(left)["tfm:arrow_up"][1] == 12.0
    assert arrows(right)["tfm:arrow_down"][1] == 6.0
    assert "1 table row(s) of other conditions are not shown" in drawn.caption
    assert "DNS (blue circles, 1 condition(s))" in drawn.caption


def test_every_size_stable_is_inf_and_marked(tmp_path):
    """Elastic spheres without gas do not cool: no unstable band, L*_c = inf for both."""
    result = linear_stability_figure(tmp_path / "e1.png", phis=[0.2], restitutions=[1.0],
                                     t_star=10.0, re_t0=1.0, rho_star=1e12,
                                     data=tmp_path / "e1.csv")
    table = pd.read_csv(result.data)
    assert len(table) == 2 and np.isinf(table["L_c_vortex"]).all()
    assert np.isinf(table["L_c_clustering"]).all() and (table["gas"] == "two_fluid").all()
    assert set(table.columns) >= {"phi", "restitution", "t_star", "re_t0", "rho_star"}
    gids = {line.get_gid() for line in result.figure.axes[0].get_lines()}
    assert {"theory:vortex:t=10:all_stable", "theory:clustering:t=0:all_stable"} <= gids
    assert "L*_c = inf" in result.caption


def test_bad_arguments_are_refused(tmp_path):
    png = tmp_path / "x.png"
    with pytest.raises(ValueError, match="gas = 'air' is not allowed"):
        linear_stability_figure(png, phis=[0.2], gas="air")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"phi = \[0.2, 1.5\] is out of range"):
        linear_stability_figure(png, phis=[0.2, 1.5])
    with pytest.raises(ValueError, match="restitution = 1.2 is out of range"):
        linear_stability_figure(png, phis=[0.2], restitutions=[1.2])
    with pytest.raises(ValueError, match="t_star = -1.0 is out of range"):
        linear_stability_figure(png, phis=[0.2], t_star=-1.0)
    with pytest.raises(ValueError, match="re_t0 = 0.0 is out of range"):
        linear_stability_figure(png, phis=[0.2], re_t0=0.0)
    with pytest.raises(ValueError, match="phi values repeat"):
        linear_stability_dataset([0.2, 0.2])
    with pytest.raises(ValueError, match=r"the suffix must be one of \['.nc', '.csv'\]"):
        linear_stability_figure(png, phis=[0.2], data=tmp_path / "x.txt")
    with pytest.raises(ValueError, match="suffix"):
        linear_stability_figure(tmp_path / "x.jpeg", phis=[0.2])
    other = frame([summary_row("dns", 0.2, 0.9, 30.0, status="all_stable", lower=10.0)])
    with pytest.raises(ValueError, match="no row of the critical-size tables is at Re_T0 = 5"):
        linear_stability_figure(png, phis=[0.2], summaries=[other])
    with pytest.raises(FileNotFoundError):
        linear_stability_figure(png, phis=[0.2], summaries=[tmp_path / "none.csv"])
    assert not png.exists()


def test_command_line(tmp_path, capsys):
    out, data, caption = tmp_path / "s.png", tmp_path / "s.csv", tmp_path / "s.txt"
    assert main(["figure", "stability", "--phi", "0.1", "0.3", "--restitution", "0.8",
                 "--t-star", "100", "--gas", "at_rest", "--out", str(out), "--data", str(data),
                 "--caption", str(caption)]) == 0
    assert out.is_file() and "Linear theory" in caption.read_text()
    table = pd.read_csv(data)
    prm = gtsh.GtshParameters(0.8, 1000.0, 5.0)
    for row in table.itertuples():
        expected = ls.critical_sizes(row.phi, prm, t_star=row.t_star, gas="at_rest")
        assert (row.L_c_vortex, row.L_c_clustering) == pytest.approx(expected, rel=1e-9)
    assert sorted(set(table["t_star"])) == [0.0, 100.0] and (table["gas"] == "at_rest").all()
    capsys.readouterr()
    assert main(["figure", "stability", "--phi", "1.5", "--out", str(out)]) == 2
    assert "phi = [1.5] is out of range" in capsys.readouterr().err
    assert main(["figure", "stability", "--t-star", "-5", "--out", str(out)]) == 2
    assert "t_star = -5.0 is out of range" in capsys.readouterr().err
    with pytest.raises(SystemExit) as err:
        main(["figure", "stability", "--gas", "air", "--out", str(out)])
    assert err.value.code == 2
    assert "invalid choice: 'air'" in capsys.readouterr().err


def test_the_subcommand_is_registered_with_the_modules_gas_models(capsys):
    parser = build_parser()
    with pytest.raises(SystemExit):
        parser.parse_args(["figure", "stability", "--help"])
    text = capsys.readouterr().out
    assert "--t-star" in text and "--summaries" in text
    for gas in ls.GAS_MODELS:
        assert parser.parse_args(["figure", "stability", "--gas", gas, "--out", "x.png"]).gas \
            == gas
    assert math.isclose(parser.parse_args(["figure", "stability", "--out", "x.png"]).t_star,
                        200.0)
