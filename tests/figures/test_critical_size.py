"""Figs. 1 and 2 on critical-size tables with known L*_c, bounds and statuses."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from matplotlib.container import ErrorbarContainer
from matplotlib.text import Annotation

from hcsflow.cli import main
from hcsflow.figures import fig1_critical_size_phi, fig2_critical_size_re
from tests.figures.synthetic import frame, summary_row

NAN = math.nan


@pytest.fixture()
def tables(tmp_path):
    """Two critical-size tables (as a study per method would write them)."""
    dns = frame([
        summary_row("dns", 0.1, 0.9, 5.0, status="bracketed", L_c=24.0, lower=20.0, upper=28.0),
        summary_row("dns", 0.2, 0.9, 5.0, status="all_stable", lower=40.0),
        summary_row("dns", 0.3, 0.8, 5.0, status="all_unstable", upper=6.0),
        summary_row("dns", 0.2, 0.9, 10.0, status="bracketed", L_c=30.0, lower=26.0,
                    upper=34.0),
    ])
    other = frame([
        summary_row("cfd_dem", 0.1, 0.9, 5.0, status="bracketed", L_c=36.0, lower=32.0,
                    upper=40.0),
        summary_row("cfd_dem", 0.3, 0.8, 5.0, status="non_monotone", L_c=15.0, lower=12.0,
                    upper=18.0),
        summary_row("tfm", 0.2, 0.9, 5.0, status="all_stable", lower=12.0),
        summary_row("tfm", 0.3, 0.9, 30.0, status="all_unstable", upper=8.0),
        summary_row("tfm", 0.3, 0.8, 10.0, status="bracketed", L_c=11.0, lower=10.0,
                    upper=12.0),
    ])
    a, b = tmp_path / "dns_critical_size.csv", tmp_path / "other_critical_size.csv"
    dns.to_csv(a, index=False)
    other.to_csv(b, index=False)
    return [a, b]


def _errorbars(ax) -> dict[str, list[tuple[float, float, float, float]]]:
    """(x, y, bar bottom, bar top) of every errorbar point, by gid of the container's line."""
    out: dict[str, list] = {}
    for c in ax.containers:
        assert isinstance(c, ErrorbarContainer)
        line, _caps, (bars,) = c.lines
        for (x, y), seg in zip(line.get_xydata(), bars.get_segments(), strict=True):
            assert seg[0][0] == pytest.approx(x) and seg[1][0] == pytest.approx(x)
            out.setdefault(line.get_gid(), []).append((x, y, seg[0][1], seg[1][1]))
    return out


def _arrows(ax) -> dict[str, list[tuple[float, float]]]:
    out: dict[str, list] = {}
    for t in ax.texts:
        if isinstance(t, Annotation) and t.arrow_patch is not None:
            out.setdefault(t.get_gid(), []).append(tuple(t.xy))
    return out


def _files_ok(result) -> None:
    for path in result.images:
        assert path.is_file() and path.stat().st_size > 5000, path
    png = next(p for p in result.images if p.suffix == ".png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    svg = next(p for p in result.images if p.suffix == ".svg")
    assert "<svg" in svg.read_text()[:2000]
    assert result.data.is_file()


def test_fig1_bars_and_arrows_are_the_tables_values(tables, tmp_path):
    result = fig1_critical_size_phi(tables, [tmp_path / "fig1.png", tmp_path / "fig1.svg"])
    _files_ok(result)
    assert result.data == tmp_path / "fig1.csv"
    plotted = pd.read_csv(result.data)
    # Only Re_T0 = 5: 6 of the 9 rows; the Re_T0 = 10 and 30 rows are ignored.
    assert len(plotted) == 6 and set(plotted["re_t0"]) == {5.0}
    assert "3 table row(s) of other conditions are not shown" in result.caption

    def row(method, phi, e):
        sel = plotted[(plotted.method == method) & np.isclose(plotted.phi, phi)
                      & np.isclose(plotted.restitution, e)]
        assert len(sel) == 1
        return sel.iloc[0]

    dns = row("dns", 0.1, 0.9)  # symmetric: 24 +- 4
    assert (dns.y, dns.bar_lower, dns.bar_upper, dns.arrow) == (24.0, 20.0, 28.0, "none")
    cfd = row("cfd_dem", 0.1, 0.9)  # bounds [32, 40]
    assert (cfd.y, cfd.bar_lower, cfd.bar_upper) == (36.0, 32.0, 40.0)
    up = row("tfm", 0.2, 0.9)  # all_stable: L*_c > 12
    assert (up.y, up.arrow) == (12.0, "up") and math.isnan(up.bar_lower)
    down = row("dns", 0.3, 0.8)  # all_unstable: L*_c <= 6
    assert (down.y, down.arrow) == (6.0, "down") and math.isnan(down.bar_upper)
    assert row("dns", 0.2, 0.9).arrow == "up"
    assert plotted["drawn"].all()

    left, right = result.figure.axes[:2]
    assert "e = 0.9" in left.get_title() and "e = 0.8" in right.get_title()
    bars = _errorbars(left)
    assert [b[1:] for b in bars["dns:value"]] == [(24.0, 20.0, 28.0)]
    assert [b[1:] for b in bars["cfd_dem:value"]] == [(36.0, 32.0, 40.0)]
    x_dns, x_cfd = bars["dns:value"][0][0], bars["cfd_dem:value"][0][0]
    # offset by method (DNS left, CFD-DEM centred, KT-TFM right), near phi = 0.1
    assert x_dns < x_cfd == pytest.approx(0.1) and x_cfd - x_dns < 0.01
    arrows = _arrows(left)
    assert [y for _, y in arrows["tfm:arrow_up"]] == [12.0]
    assert [y for _, y in arrows["dns:arrow_up"]] == [40.0]
    right_bars, right_arrows = _errorbars(right), _arrows(right)
    assert [b[1:] for b in right_bars["cfd_dem:non_monotone"]] == [(15.0, 12.0, 18.0)]
    assert [y for _, y in right_arrows["dns:arrow_down"]] == [6.0]
    assert "arrow_up" not in " ".join(right_arrows)
    legend = [t.get_text() for t in right.get_legend().get_texts()]
    assert {"DNS", "CFD-DEM", "KT-TFM"} <= set(legend)
    assert "Arrows up (2)" in result.caption and "Arrows down (1)" in result.caption


def test_fig2_panels_by_phi_and_restitution(tables, tmp_path):
    result = fig2_critical_size_re(tables, [tmp_path / "fig2.png", tmp_path / "fig2.svg"],
                                   data=tmp_path / "numbers.csv")
    _files_ok(result)
    assert result.data == tmp_path / "numbers.csv"
    axes = result.figure.axes
    assert len(axes) == 4
    titles = [ax.get_title() for ax in axes]
    assert titles == ["phi = 0.2, e = 0.9", "phi = 0.2, e = 0.8", "phi = 0.3, e = 0.9",
                      "phi = 0.3, e = 0.8"]
    # phi 0.2, e 0.9: DNS at Re 5 (arrow up from 40) and Re 10 (30 +- 4), TFM arrow up from 12
    top_left = axes[0]
    assert [b[1:] for b in _errorbars(top_left)["dns:value"]] == [(30.0, 26.0, 34.0)]
    ups = _arrows(top_left)
    assert [y for _, y in ups["dns:arrow_up"]] == [40.0]
    assert [y for _, y in ups["tfm:arrow_up"]] == [12.0]
    # phi 0.3, e 0.9: the TFM's all_unstable row at Re_T0 = 30
    (x, y), = _arrows(axes[2])["tfm:arrow_down"]
    assert y == 8.0 and x == pytest.approx(30.0, abs=1.0)
    # phi 0.3, e 0.8: DNS down at Re 5, CFD-DEM (non-monotone) and TFM at Re 10
    bars = _errorbars(axes[3])
    assert [b[1:] for b in bars["tfm:value"]] == [(11.0, 10.0, 12.0)]
    plotted = pd.read_csv(result.data)
    assert len(plotted) == 7  # the two phi = 0.1 rows are ignored
    assert set(plotted["panel"]) == set(titles) - {"phi = 0.2, e = 0.8"}
    assert "no condition in the tables" in [t.get_text() for t in axes[1].texts]


def test_bad_inputs_are_refused(tables, tmp_path):
    with pytest.raises(ValueError, match="suffix"):
        fig1_critical_size_phi(tables, [tmp_path / "fig.jpeg"])
    dup = pd.concat([pd.read_csv(tables[0])] * 2)
    with pytest.raises(ValueError, match="more than once"):
        fig1_critical_size_phi([dup], [tmp_path / "fig.png"])
    with pytest.raises(ValueError, match="lacks the column"):
        fig1_critical_size_phi([pd.read_csv(tables[0]).drop(columns="L_c_upper")],
                               [tmp_path / "fig.png"])
    with pytest.raises(ValueError, match="no row of the critical-size tables"):
        fig1_critical_size_phi(tables, [tmp_path / "fig.png"], re_t0=20.0)
    with pytest.raises(FileNotFoundError):
        fig1_critical_size_phi([tmp_path / "none.csv"], [tmp_path / "fig.png"])


def test_command_line(tables, tmp_path, capsys):
    out = [str(tmp_path / "c.png"), str(tmp_path / "c.svg")]
    assert main(["figure", "critical-size", "--summaries", *map(str, tables), "--kind", "phi",
                 "--out", *out, "--caption", str(tmp_path / "c.txt")]) == 0
    assert (tmp_path / "c.csv").is_file() and (tmp_path / "c.svg").is_file()
    assert "Critical size" in (tmp_path / "c.txt").read_text()
    assert main(["figure", "critical-size", "--summaries", *map(str, tables), "--kind", "re",
                 "--phi", "0.3", "--out", str(tmp_path / "r.png")]) == 0
    assert len(pd.read_csv(tmp_path / "r.csv")) == 4
    capsys.readouterr()
    assert main(["figure", "critical-size", "--summaries", str(tmp_path / "missing.csv"),
                 "--kind", "phi", "--out", out[0]]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["figure", "critical-size", "--summaries", *map(str, tables), "--kind", "phi",
                 "--out", str(tmp_path / "c.gif")]) == 2
    with pytest.raises(SystemExit) as err:
        main(["figure", "critical-size", "--summaries", str(tables[0]), "--kind", "x",
              "--out", out[0]])
    assert err.value.code == 2


def test_fig2_names_a_fall_against_the_papers_trend(tmp_path):
    """The paper: L*_c grows with Re_T0. A CFD-DEM L*_c falling from 15 [12, 18] at Re_T0 5
    to 9 [6, 10] at 10 is named in the caption (bounds apart); a rising one is not."""
    from hcsflow.figures.critical_size import fig2_critical_size_re
    from tests.figures.synthetic import frame, summary_row

    rows = [summary_row("cfd_dem", 0.3, 0.8, 5, status="bracketed", L_c=15, lower=12, upper=18),
            summary_row("cfd_dem", 0.3, 0.8, 10, status="bracketed", L_c=8, lower=6, upper=10),
            summary_row("tfm", 0.3, 0.8, 5, status="bracketed", L_c=10, lower=8, upper=12),
            summary_row("tfm", 0.3, 0.8, 10, status="bracketed", L_c=14, lower=12, upper=16)]
    result = fig2_critical_size_re([frame(rows)], [tmp_path / "f.png"], phis=[0.3],
                                   restitutions=[0.8])
    assert "CFD-DEM at phi 0.3, e 0.8: L*_c falls from 15 at Re_T0 5 to 8" in result.caption
    assert "the bounds do not overlap" in result.caption
    assert "KT-TFM at phi" not in result.caption


def test_fig2_reads_no_fall_into_a_condition_stable_at_every_size(tmp_path):
    """L*_c > 24 at Re_T0 5 and > 20 at 10 (every size stable, as the CFD-DEM's phi 0.3, e 0.9
    with the Gaussian kernel): the second is only bounded below, so no fall is named; a
    bracketed 14 [12, 16] below an open > 20 is a fall, and certain."""
    from hcsflow.figures.critical_size import fig2_critical_size_re
    from tests.figures.synthetic import frame, summary_row

    rows = [summary_row("cfd_dem", 0.3, 0.9, 5, status="all_stable", lower=24),
            summary_row("cfd_dem", 0.3, 0.9, 10, status="all_stable", lower=20),
            summary_row("cfd_dem", 0.3, 0.8, 5, status="all_stable", lower=20),
            summary_row("cfd_dem", 0.3, 0.8, 10, status="bracketed", L_c=14, lower=12,
                        upper=16)]
    result = fig2_critical_size_re([frame(rows)], [tmp_path / "f.png"], phis=[0.3],
                                   restitutions=[0.9, 0.8])
    assert "e 0.9: L*_c falls" not in result.caption
    assert "e 0.8: L*_c falls from 20 at Re_T0 5 to 14 at Re_T0 10" in result.caption
    assert "the bounds do not overlap" in result.caption
