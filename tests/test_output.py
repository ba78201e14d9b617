"""The run-output contract: construction, validation, atomic writing and reading."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from hcsflow import output
from hcsflow.output import (
    REQUIRED_ATTRS,
    REQUIRED_VARIABLES,
    SPECTRUM_VARIABLES,
    RunFileError,
    open_runs,
    read_run,
    run_dataset,
    validate_run,
    write_run,
)

N_T = 21
N_MODES = 4


def _attrs(method: str = "dns", **overrides: object) -> dict[str, object]:
    attrs: dict[str, object] = {
        "method": method,
        "phi": 0.1,
        "restitution": 0.9,
        "re_t0": 5.0,
        "rho_star": 1000.0,
        "box_length": 24.0,
        "seed": 1234,
        "replicate": 2,
        "t_end": 200.0,
        "solver": {"n_cells": 32, "drift_removal": True},
    }
    attrs.update(overrides)
    return attrs


def _spectra(n_t: int = N_T, n_modes: int = N_MODES) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(7)
    return {name: rng.uniform(0.1, 2.0, size=(n_t, n_modes)) for name in SPECTRUM_VARIABLES}


def _run(method: str = "dns", **attr_overrides: object) -> xr.Dataset:
    t = np.linspace(0.0, 200.0, N_T)
    dphi = 0.001 + 1e-5 * t if method == "tfm" else None
    return run_dataset(
        t,
        (1.0 + 0.01 * t) ** -2,
        _spectra(),
        dphi_max=dphi,
        attrs=_attrs(method, **attr_overrides),
    )


@pytest.mark.parametrize("method", ["dns", "cfd_dem", "tfm"])
def test_run_dataset_meets_contract(method: str) -> None:
    ds = _run(method)
    assert validate_run(ds) == []
    assert ds["t_star"].attrs["units"] == "d/sqrt(T0)"
    np.testing.assert_array_equal(ds["mode"].values, np.arange(1, N_MODES + 1))
    for name in REQUIRED_VARIABLES:
        assert "units" in ds[name].attrs
    assert ds["T_ratio"].dims == ("t_star",)
    for name in SPECTRUM_VARIABLES:
        assert ds[name].dims == ("t_star", "mode")
    assert ("dphi_max" in ds) == (method == "tfm")
    for key in REQUIRED_ATTRS:
        assert key in ds.attrs
    # Nested method settings are flattened, bools become ints (netCDF has no bool attribute).
    assert ds.attrs["solver.n_cells"] == 32
    assert ds.attrs["solver.drift_removal"] == 1
    assert any(k.startswith("version_") for k in ds.attrs)


def test_run_dataset_keeps_dataset_units_and_caller_versions() -> None:
    t = np.linspace(0.0, 200.0, N_T)
    spectra = xr.Dataset(
        {
            name: (("t_star", "mode"), values, {"units": "custom"})
            for name, values in _spectra().items()
        },
        coords={"t_star": t, "mode": np.arange(1, N_MODES + 1)},
    )
    ds = run_dataset(t, np.ones(N_T), spectra, attrs=_attrs(version_external_solver="3.2"))
    assert validate_run(ds) == []
    assert ds["P"].attrs["units"] == "custom"
    assert ds.attrs["version_external_solver"] == "3.2"


def test_run_dataset_rejects_tfm_without_dphi_max() -> None:
    t = np.linspace(0.0, 200.0, N_T)
    with pytest.raises(ValueError, match="dphi_max"):
        run_dataset(t, np.ones(N_T), _spectra(), attrs=_attrs("tfm"))


def test_run_dataset_rejects_shape_mismatch() -> None:
    t = np.linspace(0.0, 200.0, N_T)
    with pytest.raises(ValueError, match="T_ratio"):
        run_dataset(t, np.ones(N_T - 1), _spectra(), attrs=_attrs())
    with pytest.raises(ValueError, match=r"spectra\['R'\]"):
        run_dataset(t, np.ones(N_T), {**_spectra(), "R": np.ones((N_T - 1, 4))}, attrs=_attrs())


def _drop_var(name: str) -> Callable[[xr.Dataset], xr.Dataset]:
    return lambda ds: ds.drop_vars(name)


def _drop_attr(name: str) -> Callable[[xr.Dataset], xr.Dataset]:
    def f(ds: xr.Dataset) -> xr.Dataset:
        out = ds.copy()
        del out.attrs[name]
        return out

    return f


def _set_attr(name: str, value: object) -> Callable[[xr.Dataset], xr.Dataset]:
    def f(ds: xr.Dataset) -> xr.Dataset:
        return ds.assign_attrs({name: value})

    return f


def _nan_in_t_ratio(ds: xr.Dataset) -> xr.Dataset:
    out = ds.copy(deep=True)
    out["T_ratio"].values[5] = np.nan
    return out


def _negative_spectrum(ds: xr.Dataset) -> xr.Dataset:
    out = ds.copy(deep=True)
    out["R_axis"].values[3, 1] = -1.0
    return out


def _non_monotone_t(ds: xr.Dataset) -> xr.Dataset:
    t = ds["t_star"].values.copy()
    t[4], t[5] = t[5], t[4]
    return ds.assign_coords(t_star=("t_star", t, dict(ds["t_star"].attrs)))


def _wrong_dims(ds: xr.Dataset) -> xr.Dataset:
    return ds.assign(P_long=ds["P_long"].transpose("mode", "t_star"))


def _wrong_modes(ds: xr.Dataset) -> xr.Dataset:
    return ds.assign_coords(mode=("mode", np.arange(0, N_MODES), {"units": "1"}))


def _wrong_t_units(ds: xr.Dataset) -> xr.Dataset:
    return ds.assign_coords(t_star=("t_star", ds["t_star"].values, {"units": "s"}))


def _short_series(ds: xr.Dataset) -> xr.Dataset:
    return ds.isel(t_star=slice(0, N_T - 2))


def _no_versions(ds: xr.Dataset) -> xr.Dataset:
    out = ds.copy()
    out.attrs = {k: v for k, v in ds.attrs.items() if not k.startswith("version_")}
    return out


def _no_units(ds: xr.Dataset) -> xr.Dataset:
    out = ds.copy()
    out["T_ratio"].attrs = {}
    return out


CORRUPTIONS: dict[str, tuple[Callable[[xr.Dataset], xr.Dataset], str]] = {
    "missing R": (_drop_var("R"), "missing variable 'R'"),
    "missing P_trans_axis": (_drop_var("P_trans_axis"), "missing variable 'P_trans_axis'"),
    "missing T_ratio": (_drop_var("T_ratio"), "missing variable 'T_ratio'"),
    "missing phi": (_drop_attr("phi"), "missing attribute 'phi'"),
    "missing seed": (_drop_attr("seed"), "missing attribute 'seed'"),
    "missing t_end": (_drop_attr("t_end"), "missing attribute 't_end'"),
    "bad method": (_set_attr("method", "lbm"), "'method' = 'lbm'"),
    "phi out of range": (_set_attr("phi", 1.2), "'phi' = 1.2 is outside (0, 1)"),
    "restitution zero": (_set_attr("restitution", 0.0), "'restitution' = 0.0 is outside"),
    "phi as text": (_set_attr("phi", "0.1"), "'phi' = '0.1' must be a real number"),
    "replicate float": (_set_attr("replicate", 1.5), "'replicate' = 1.5 must be an integer"),
    "NaN in T_ratio": (_nan_in_t_ratio, "'T_ratio' has 1 NaN/inf"),
    "negative spectrum": (_negative_spectrum, "'R_axis' has negative values"),
    "non-monotone t_star": (_non_monotone_t, "not strictly increasing"),
    "wrong dims": (_wrong_dims, "'P_long' must have dims ('t_star', 'mode')"),
    "wrong modes": (_wrong_modes, "'mode' must be 1..4"),
    "wrong t units": (_wrong_t_units, "units 'd/sqrt(T0)'"),
    "ends before t_end": (_short_series, "before the run's t_end = 200"),
    "no versions": (_no_versions, "version_"),
    "no units": (_no_units, "'T_ratio' has no 'units'"),
}


@pytest.mark.parametrize("case", list(CORRUPTIONS), ids=list(CORRUPTIONS))
def test_validate_run_names_each_problem(case: str) -> None:
    corrupt, expected = CORRUPTIONS[case]
    problems = validate_run(corrupt(_run()))
    assert len(problems) == 1, problems
    assert expected in problems[0]


def test_validate_run_lists_every_problem_at_once() -> None:
    ds = _drop_attr("seed")(_drop_var("P_axis")(_nan_in_t_ratio(_run())))
    problems = validate_run(ds)
    assert len(problems) == 3
    joined = "\n".join(problems)
    for text in ("'P_axis'", "'seed'", "NaN"):
        assert text in joined


def test_dphi_max_required_for_tfm_only() -> None:
    assert validate_run(_run("dns")) == []
    problems = validate_run(_run("tfm").drop_vars("dphi_max"))
    assert problems == ["missing variable 'dphi_max' (required for method 'tfm')"]


@pytest.mark.parametrize("method", ["dns", "tfm"])
def test_round_trip(tmp_path: Path, method: str) -> None:
    ds = _run(method)
    path = write_run(ds, tmp_path / "sub" / "run.nc")
    back = read_run(path)
    # netCDF-4 stores float64 exactly: the round trip must be bit-for-bit.
    for name in ds.variables:
        np.testing.assert_array_equal(back[name].values, ds[name].values)
        assert back[name].attrs.get("units") == ds[name].attrs.get("units")
    for key, value in ds.attrs.items():
        assert back.attrs[key] == value
    assert sorted(p.name for p in path.parent.iterdir()) == ["run.nc"]


def test_write_run_refuses_invalid_and_writes_nothing(tmp_path: Path) -> None:
    bad = _drop_var("R")(_run())
    target = tmp_path / "run.nc"
    with pytest.raises(RunFileError, match="missing variable 'R'") as info:
        write_run(bad, target)
    assert str(target) in str(info.value)
    assert list(tmp_path.iterdir()) == []


def test_failed_write_leaves_no_file_and_keeps_previous(tmp_path: Path) -> None:
    target = tmp_path / "run.nc"
    write_run(_run(), target)
    before = target.read_bytes()
    # A dict attribute passes the contract but cannot be stored in netCDF: the write fails
    # after the temporary file was created.
    unwritable = _run().assign_attrs(settings_blob={"a": 1})
    assert validate_run(unwritable) == []
    with pytest.raises(TypeError):
        write_run(unwritable, target)
    assert target.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["run.nc"]

    fresh = tmp_path / "fresh.nc"
    with pytest.raises(TypeError):
        write_run(unwritable, fresh)
    assert not fresh.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["run.nc"]


def test_read_run_lists_everything_missing(tmp_path: Path) -> None:
    ds = _run().drop_vars(["R", "P_long_axis"])
    del ds.attrs["seed"]
    del ds.attrs["restitution"]
    path = tmp_path / "incomplete.nc"
    ds.to_netcdf(path)  # bypasses write_run on purpose
    with pytest.raises(RunFileError) as info:
        read_run(path)
    err = info.value
    assert isinstance(err, ValueError)
    assert err.path == str(path)
    assert str(path) in str(err)
    assert len(err.problems) == 4
    for text in ("'R'", "'P_long_axis'", "'seed'", "'restitution'"):
        assert text in str(err)


def test_read_run_not_netcdf(tmp_path: Path) -> None:
    path = tmp_path / "run.nc"
    path.write_text("this is not netCDF\n")
    with pytest.raises(RunFileError, match="not a readable netCDF file") as info:
        read_run(path)
    assert str(path) in str(info.value)
    with pytest.raises(FileNotFoundError, match="absent.nc"):
        read_run(tmp_path / "absent.nc")


def test_open_runs_reports_every_bad_file(tmp_path: Path) -> None:
    good = [write_run(_run(replicate=i), tmp_path / f"good{i}.nc") for i in range(2)]
    runs = open_runs(good)
    assert [int(r.attrs["replicate"]) for r in runs] == [0, 1]

    bad1 = tmp_path / "bad1.nc"
    _run().drop_vars("P").to_netcdf(bad1)
    bad2 = tmp_path / "bad2.nc"
    bad2.write_text("x")
    with pytest.raises(RunFileError) as info:
        open_runs([good[0], bad1, good[1], bad2])
    text = str(info.value)
    assert "2 of 4 run files" in text
    assert f"{bad1}: missing variable 'P'" in text
    assert str(bad2) in text
    assert str(good[0]) not in text


def test_contract_lists() -> None:
    assert output.REQUIRED_VARIABLES[0] == "T_ratio"
    assert set(output.SPECTRUM_VARIABLES) == {
        f"{q}{suffix}"
        for q in ("R", "P", "P_long", "P_trans")
        for suffix in ("", "_average", "_floor", "_axis")
    }
    assert set(REQUIRED_ATTRS) == {
        "method",
        "phi",
        "restitution",
        "re_t0",
        "rho_star",
        "box_length",
        "seed",
        "replicate",
        "t_end",
    }


# ------------------------------------------------------------------------------------------------
# Run files written before the shell sums
# ------------------------------------------------------------------------------------------------
LEGACY = ("R", "P", "P_long", "P_trans", "R_axis", "P_axis", "P_long_axis", "P_trans_axis")


# Vectors per mode, from r3(s) = 6, 12, 8, 6, 24, 24, 0, 12, 30, 24, 24, 8, 24, 48, 0, 6, 48, 36,
# 24, 24, 48, 24, 0, 24 (s = |n|^2 = 1..24): round(|n|) = 4 is s in 13..20, floor(|n|) = 4 is
# s in 16..24.
ROUND_COUNTS = [18, 62, 98, 210]
FLOOR_COUNTS = [26, 66, 158, 234]


def _legacy_file(tmp_path: Path, n_vectors: list[int] | None = tuple(ROUND_COUNTS)) -> Path:
    """A run file in the earlier layout: shell and axis averages, no spectra_convention."""
    new = _run()
    ds = new.drop_vars([*SPECTRUM_VARIABLES, "n_vectors", "spectrum_variant"])
    for key in ("spectra_convention", "spectra_variants"):
        del ds.attrs[key]
    rng = np.random.default_rng(3)
    for name in LEGACY:
        ds[name] = (("t_star", "mode"), rng.uniform(0.1, 2.0, (N_T, N_MODES)),
                    {"units": "1" if name.startswith("R") else "T0",
                     "definition": "average over all integer vectors n with round(|n|) = m"})
    if n_vectors is not None:
        ds["n_vectors"] = ("mode", np.array(n_vectors))
    path = tmp_path / "legacy.nc"
    ds.to_netcdf(path)
    return path


def test_legacy_file_is_converted_exactly_on_reading(tmp_path: Path) -> None:
    path = _legacy_file(tmp_path)
    with xr.open_dataset(path) as raw:
        stored = raw.load()
    assert validate_run(stored)  # the raw file does not meet the contract: never misread
    assert any("spectra_convention" in p for p in validate_run(stored))
    ds = read_run(path)
    counts = np.array(ROUND_COUNTS, dtype=float)
    for q in ("R", "P", "P_long", "P_trans"):
        np.testing.assert_array_equal(ds[f"{q}_average"].values, stored[q].values)
        np.testing.assert_allclose(ds[q].values, stored[q].values * counts, rtol=1e-15)
        np.testing.assert_allclose(ds[f"{q}_axis"].values, 6.0 * stored[f"{q}_axis"].values,
                                   rtol=1e-15)
        assert f"{q}_floor" not in ds
    assert ds.attrs["spectra_variants"] == "sum average axis"
    assert "average" in ds.attrs["spectra_converted_from"]
    assert validate_run(ds) == []
    np.testing.assert_array_equal(ds["n_vectors"].sel(spectrum_variant="sum").values, counts)
    # A file without n_vectors (the DNS wrote none) converts the same way.
    assert read_run(_legacy_file(tmp_path, None)).identical(ds)


def test_legacy_file_that_is_not_averages_is_refused(tmp_path: Path) -> None:
    with pytest.raises(RunFileError, match="shell counts"):
        read_run(_legacy_file(tmp_path, [1, 2, 3, 4]))
    path = _legacy_file(tmp_path)
    with xr.open_dataset(path) as raw:
        ds = raw.load()
    ds["R"].attrs["definition"] = "sum over round(|n|) = m"
    ds.to_netcdf(tmp_path / "other.nc")
    with pytest.raises(RunFileError, match="not an average.*rerun it"):
        read_run(tmp_path / "other.nc")
    ds.drop_vars("P_axis").to_netcdf(tmp_path / "partial.nc")
    with pytest.raises(RunFileError, match="missing.*P_axis"):
        read_run(tmp_path / "partial.nc")


def test_new_files_record_the_convention(tmp_path: Path) -> None:
    ds = read_run(write_run(_run(), tmp_path / "run.nc"))
    assert ds.attrs["spectra_convention"] == output.SPECTRA_CONVENTION
    assert ds.attrs["spectra_variants"].split() == ["sum", "average", "floor", "axis"]
    np.testing.assert_array_equal(ds["n_vectors"].sel(spectrum_variant="floor").values,
                                  FLOOR_COUNTS)
    wrong = _run()
    wrong.attrs["spectra_convention"] = "shell_average_v1"
    assert any("spectra_convention" in p for p in validate_run(wrong))


def _flip_a_data_byte(path: Path, values: np.ndarray) -> None:
    """Change one byte inside the stored data of ``values`` (found by its bytes in the file)."""
    raw = bytearray(path.read_bytes())
    at = raw.find(np.ascontiguousarray(values, dtype=np.float64).tobytes()[:16])
    assert at > 0, "the data were not found in the file"
    raw[at + 5] ^= 0x5A
    path.write_bytes(bytes(raw))


def test_every_written_netcdf_carries_checksums_and_a_flipped_byte_names_the_file(
        tmp_path: Path) -> None:
    """Run files, initial states and final states are written with HDF5's fletcher32 checksum
    on every variable; a changed byte of the data is then a read error that names the file and
    says it is damaged (without the checksum the same byte read back as a wrong number)."""
    import netCDF4

    from hcsflow.initial import initial_state_dataset, read_initial_state, write_initial_state
    from hcsflow.snapshot import particle_state, read_state, write_state

    run = _run()
    state = initial_state_dataset(0.2, 6.0, 1, 0)
    final = particle_state(state["position"].values, state["velocity"].values, 6.0, 2.0, {})
    cases = [
        (write_run(run, tmp_path / "run.nc"), run["T_ratio"].values, read_run,
         RunFileError),
        (write_initial_state(state, tmp_path / "init.nc"), state["velocity"].values,
         lambda p: read_initial_state(p), ValueError),
        (write_state(final, tmp_path / "final.nc"), final["position"].values, read_state,
         ValueError),
    ]
    for path, values, reader, error in cases:
        with netCDF4.Dataset(path) as nc:
            assert all(v.filters()["fletcher32"] for v in nc.variables.values()), path
        _flip_a_data_byte(path, values)
        with pytest.raises(error, match="damaged") as info:
            reader(path)
        assert str(path) in str(info.value)
    # the same flip in a file written without the checksum reads back, wrongly
    plain = tmp_path / "plain.nc"
    run.to_netcdf(plain, engine="netcdf4")
    _flip_a_data_byte(plain, run["T_ratio"].values)
    with xr.open_dataset(plain) as back:
        assert not np.array_equal(back["T_ratio"].values, run["T_ratio"].values)
