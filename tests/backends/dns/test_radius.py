"""Runs at the hydrodynamic radius (``radius``): the committed calibration table checked against
Zick & Homsy's drag in a dense array (where it was not fitted), and a tiny real run that records
its radii."""

from __future__ import annotations

import pytest

from hcsflow.backends.dns import radius


def test_calibrated_radius_gives_zick_homsy_drag_in_a_dense_array():
    """The committed calibration (against Hasimoto's dilute series in a cell of 3 d) checked
    where it was not fitted: spheres of the table's input radius at 10 nodes per d in a simple
    cubic array of 16 nodes (phi 0.128 with the hydrodynamic radius d/2), the drag averaged over
    the calibration's 8 sub-grid positions, normalised with a_h = d/2, against Zick & Homsy's
    Table 2 (1982; typed in tests/backends/dns/test_validate.py, interpolated between 0.125 and
    0.216). Measured: 0.1% below it; an input radius of d/2 instead reads 2.1% above, so the
    test can tell a calibrated table from an uncalibrated one (tolerance 0.7%)."""
    import math

    from hcsflow.backends.dns.stokes import fixed_sphere_drag, zick_homsy_k

    res, n = 10, 16
    phi = (math.pi / 6.0) * (res / n) ** 3

    def mean_k(input_radius: float) -> float:
        ks = []
        for offset in radius.POSITIONS:
            run = fixed_sphere_drag(n, input_radius, 1.0 / 6.0, 3.0 / 16.0, "float64", "cpu",
                                    1e-5, 40000, offset=tuple(offset))
            ks.append(run["force"] / (6.0 * math.pi * run["mu"] * 0.5 * res
                                      * run["superficial_velocity"]))
        return sum(ks) / len(ks)

    reference = zick_homsy_k(phi)
    calibrated = mean_k(radius._table()[str(res)]["input_radius"] * res)
    assert calibrated == pytest.approx(reference, rel=7e-3)
    assert abs(mean_k(0.5 * res) / reference - 1.0) > 0.015


def test_table_reaches_half_d_at_every_resolution():
    table = radius._table()
    assert "10" in table
    for key, entry in table.items():
        assert abs(entry["hydrodynamic_radius"] / 0.5 - 1.0) < 0.01, (key, entry)
        assert abs(entry["input_radius"] / 0.5 - 1.0) < 0.05, (key, entry)


def test_run_radii_modes_and_errors():
    hyd = radius.run_radii(10, "hydrodynamic")
    inp = radius.run_radii(10, "input")
    assert inp["input_radius"] == 0.5 and hyd["contact_radius"] == inp["contact_radius"] == 0.5
    assert hyd["hydrodynamic_radius"] == pytest.approx(0.5, rel=0.01)
    with pytest.raises(ValueError, match="dns.radius_calibration"):
        radius.run_radii(10, "nominal")
    with pytest.raises(ValueError, match=r"dns.resolution .* \[4, 64\]"):
        radius.run_radii(3, "hydrodynamic")


@pytest.mark.parametrize("mode", ["hydrodynamic", "input"])
def test_run_records_its_radii(mode):
    # A real run at 10 nodes per d: L* 2 (20^3 nodes, 3 spheres), 34 steps.
    from hcsflow.backends.dns.hcs import run_hcs

    ds = run_hcs(phi=0.2, restitution=0.9, re_t0=5.0, box_length=2.0, t_end=0.1, seed=11,
                 resolution=10, output_interval=0.1, radius_calibration=mode,
                 log=lambda line: None)
    entry = radius.calibration(10)
    assert ds.attrs["radius_calibration"] == mode
    assert ds.attrs["radius_units"] == "d"
    if mode == "hydrodynamic":
        assert ds.attrs["hydrodynamic_radius"] == pytest.approx(0.5, rel=0.01)
        assert ds.attrs["input_radius"] == pytest.approx(entry["input_radius"], rel=1e-12)
    else:
        assert ds.attrs["input_radius"] == 0.5
        assert ds.attrs["hydrodynamic_radius"] == pytest.approx(
            entry["hydrodynamic_radius_at_half_d"], rel=1e-12)
    assert ds["T_ratio"].values[-1] < 1.0


def test_config_check_names_a_resolution_without_calibration():
    from hcsflow.backends.dns.backend import BACKEND
    from hcsflow.backends.dns.settings import DNSSettings
    from hcsflow.case import RunCase
    from hcsflow.schema import ConfigError

    case = RunCase(0.2, 0.9, 5.0, 4.0, 10.0)
    assert DNSSettings().resolution == 10 and DNSSettings().radius_calibration == "hydrodynamic"
    BACKEND.check(case, DNSSettings.from_mapping({"resolution": 10}))
    with pytest.raises(ConfigError, match=r"dns.resolution = 16 .*dns.radius_calibration: input"):
        BACKEND.check(case, DNSSettings.from_mapping({"resolution": 16}))
    BACKEND.check(case, DNSSettings.from_mapping({"resolution": 16,
                                                  "radius_calibration": "input"}))
    with pytest.raises(ConfigError, match="dns.radius_calibration"):
        DNSSettings.from_mapping({"radius_calibration": "nominal"})
