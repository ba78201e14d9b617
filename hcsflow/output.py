"""The run-output contract: one netCDF file per simulation run, whatever the method.

Every backend (``dns``, ``cfd_dem``, ``tfm``) writes the same layout, so the onset criteria
(:mod:`hcsflow.criteria`) and the figures read all methods alike.

Layout
------
Coordinates
    ``t_star`` (units ``d/sqrt(T0)``): output times ``t* = t sqrt(T0)/d``, strictly increasing.
    ``mode`` (units ``1``): spectral mode index ``m = 1 .. n_modes``.
Variables
    ``T_ratio`` (``t_star``): granular temperature ``T/T0``.
    ``R``, ``P`` (``t_star, mode``): mass and momentum spectra, the shell sums
    ``R_m = sum |rho_k|^2`` and ``P_m = sum |J_k|^2`` over all integer vectors ``n`` (both signs)
    with ``round(|n|) = m``, where ``k = 2 pi n / L``, ``rho_k = (1/N) sum_j exp(-i k.x_j)`` and
    ``J_k = (1/N) sum_j v_j exp(-i k.x_j)``; ``R`` is dimensionless, ``P`` is in units of ``T0``.
    ``P_long``, ``P_trans``: the momentum spectrum split into the part of ``J_k`` along ``k`` and
    the part normal to it (``P = P_long + P_trans``).
    The same four with the suffix ``_average`` (shell averages), ``_floor`` (sums over
    ``floor(|n|) = m``) and ``_axis`` (sums over ``n = +-m e_x, +-m e_y, +-m e_z``): the
    variants of :data:`hcsflow.spectra.VARIANTS`, so that a criterion can be re-evaluated with
    another definition without rerunning.
    ``n_vectors`` (``spectrum_variant, mode``): the number of vectors in each mode and variant.
    ``dphi_max`` (``t_star``): ``(max phi_ijk - min phi_ijk)/phi``, required where the method's
    criterion needs it (``required_variables`` of its backend's criterion: the TFM's),
    optional for the others.
Attributes
    Every parameter of the run (:data:`REQUIRED_ATTRS` and any method setting), the software
    versions (keys starting with ``version_``), ``spectra_convention`` (:data:`SPECTRA_CONVENTION`)
    and ``spectra_variants`` (the variants the file holds).

Run files written before the shell sums (no ``spectra_convention``; their ``R``, ``P`` and
``*_axis`` variables are shell and axis averages) are converted exactly on reading
(:func:`read_run`): the averages become the ``average`` variant, ``sum = average x n_vectors``,
``axis = 6 x`` the old axis average. The ``floor`` binning cannot be recovered from them, so such a
file lists ``spectra_variants = "sum average axis"`` and records ``spectra_converted_from``.

Files are written atomically (:func:`write_run`): a job killed while writing leaves no file at the
target path, only a hidden temporary one.
"""

from __future__ import annotations

import glob
import numbers
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from hcsflow import spectra as _spectra
from hcsflow._atomic import write_netcdf
from hcsflow._checks import UnreadableNetcdf, load_netcdf
from hcsflow.backends import BACKENDS
from hcsflow.provenance import netcdf_attrs, software_versions
from hcsflow.snapshot import FINAL_STATE_SUFFIX
from hcsflow.units import T_END_RTOL, T_STAR_UNITS

#: The spectra definitions of the run files this version writes (:mod:`hcsflow.spectra`).
SPECTRA_CONVENTION = _spectra.CONVENTION
#: Spectrum variables of one variant, each along ``(t_star, mode)``.
VARIANT_VARIABLES: dict[str, tuple[str, ...]] = {
    variant: tuple(_spectra.spectrum_name(q, variant) for q in _spectra.QUANTITIES)
    for variant in _spectra.VARIANTS
}
#: Spectrum variables of every variant, each along ``(t_star, mode)``.
SPECTRUM_VARIABLES: tuple[str, ...] = tuple(
    name for names in VARIANT_VARIABLES.values() for name in names
)
#: Variables every run file holds (``dphi_max`` too where the method's criterion needs it; a
#: converted older file lacks the ``floor`` variant, see :func:`read_run`).
REQUIRED_VARIABLES: tuple[str, ...] = ("T_ratio", *SPECTRUM_VARIABLES)
#: Attributes every run file holds (software versions, ``version_*``, are required as well).
REQUIRED_ATTRS: tuple[str, ...] = (
    "method",
    "phi",
    "restitution",
    "re_t0",
    "rho_star",
    "box_length",
    "seed",
    "replicate",
    "t_end",
)


_DEFAULT_UNITS: dict[str, str] = {
    "T_ratio": "1",
    "dphi_max": "1",
    **{n: ("1" if n.startswith("R") else "T0") for n in SPECTRUM_VARIABLES},
}
_LONG_NAMES: dict[str, str] = {
    "T_ratio": "granular temperature T/T0",
    "dphi_max": "(max phi_ijk - min phi_ijk)/phi",
    **{
        _spectra.spectrum_name(q, v): f"{q} spectrum, {v}: {_spectra.variant_definition(v)}"
        for q in _spectra.QUANTITIES
        for v in _spectra.VARIANTS
    },
}

# Allowed ranges of the numeric parameters: (low, high, low_inclusive, high_inclusive).
_ATTR_RANGES: dict[str, tuple[float, float, bool, bool]] = {
    "phi": (0.0, 1.0, False, False),
    "restitution": (0.0, 1.0, False, True),
    "re_t0": (0.0, np.inf, False, False),
    "rho_star": (0.0, np.inf, False, False),
    "box_length": (0.0, np.inf, False, False),
    "t_end": (0.0, np.inf, False, False),
}


class RunFileError(ValueError):
    """A run file that does not meet the contract; ``path`` and every ``problems`` entry named."""

    def __init__(self, path: str | os.PathLike[str], problems: list[str]) -> None:
        self.path = str(path)
        self.problems = list(problems)
        lines = "\n".join(f"  - {p}" for p in self.problems)
        super().__init__(
            f"run file {self.path!r} does not meet the run-output contract "
            f"({len(self.problems)} problem(s)):\n{lines}"
        )


def _is_real(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _is_integer(value: Any) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))


def _range_text(low: float, high: float, low_inc: bool, high_inc: bool) -> str:
    return f"{'[' if low_inc else '('}{low:g}, {high:g}{']' if high_inc else ')'}"


def _in_range(x: float, low: float, high: float, low_inc: bool, high_inc: bool) -> bool:
    above = x >= low if low_inc else x > low
    below = x <= high if high_inc else x < high
    return bool(np.isfinite(x) and above and below)


def run_dataset(
    t_star: Any,
    T_ratio: Any,
    spectra: xr.Dataset | Mapping[str, Any],
    *,
    dphi_max: Any | None = None,
    attrs: Mapping[str, Any],
) -> xr.Dataset:
    """Assemble one run's output in the contract layout and check it.

    Parameters
    ----------
    t_star : (n_t,) array
        Output times ``t* = t sqrt(T0)/d``, strictly increasing.
    T_ratio : (n_t,) array
        Granular temperature ``T/T0`` at those times.
    spectra : xarray.Dataset or mapping of (n_t, n_modes) arrays
        Every name in :data:`SPECTRUM_VARIABLES`, along ``(t_star, mode)``, modes ``1..n_modes``.
        A Dataset's ``units`` attributes are kept; arrays get the defaults (``R*``: ``1``,
        ``P*``: ``T0``). Extra variables are kept as they are.
    dphi_max : (n_t,) array, optional
        ``(max phi_ijk - min phi_ijk)/phi``; required when the method's criterion needs it.
    attrs : mapping
        Every name in :data:`REQUIRED_ATTRS` plus any method setting; nested mappings are
        flattened to ``outer.inner`` keys. The software versions of this environment are added
        (keys the caller already gives, e.g. an external solver's ``version_*``, are kept).

    Returns
    -------
    xarray.Dataset
        The run in the contract layout.

    Raises
    ------
    ValueError
        Listing every problem :func:`validate_run` finds, or shapes that do not fit together.
    """
    t = np.asarray(t_star, dtype=float)
    if t.ndim != 1:
        raise ValueError(f"t_star must be 1-D, got shape {t.shape}")
    n_t = t.size
    temp = np.asarray(T_ratio, dtype=float)
    if temp.shape != (n_t,):
        raise ValueError(f"T_ratio must have shape ({n_t},) like t_star, got {temp.shape}")

    coords: dict[str, Any] = {"t_star": ("t_star", t, {"units": T_STAR_UNITS, "long_name": "t*"})}
    data_vars: dict[str, Any] = {"T_ratio": (("t_star",), temp, {})}

    if isinstance(spectra, xr.Dataset):
        if "t_star" in spectra.coords:
            given = np.asarray(spectra["t_star"].values, dtype=float)
            if given.shape != t.shape or not np.array_equal(given, t):
                raise ValueError("spectra's t_star coordinate differs from the t_star argument")
        for name, var in spectra.data_vars.items():
            if set(var.dims) != {"t_star", "mode"}:
                raise ValueError(
                    f"spectra variable {name!r} must have dims ('t_star', 'mode'), got {var.dims}"
                )
            data_vars[str(name)] = (
                ("t_star", "mode"),
                np.asarray(var.transpose("t_star", "mode").values),
                dict(var.attrs),
            )
        if "mode" in spectra.coords:
            modes = np.asarray(spectra["mode"].values)
        else:
            modes = None
    elif isinstance(spectra, Mapping):
        modes = None
        for name, values in spectra.items():
            arr = np.asarray(values, dtype=float)
            if arr.ndim != 2 or arr.shape[0] != n_t:
                raise ValueError(
                    f"spectra[{name!r}] must have shape ({n_t}, n_modes), got {arr.shape}"
                )
            data_vars[str(name)] = (("t_star", "mode"), arr, {})
    else:
        raise ValueError(
            "spectra must be an xarray.Dataset or a mapping of arrays, "
            f"got {type(spectra).__name__}"
        )

    widths = {name: v[1].shape[1] for name, v in data_vars.items() if v[0] == ("t_star", "mode")}
    if len(set(widths.values())) > 1:
        raise ValueError(f"spectra have different numbers of modes: {widths}")
    n_modes = next(iter(widths.values()), 0)
    if modes is None:
        modes = np.arange(1, n_modes + 1)
    coords["mode"] = ("mode", modes, {"units": "1", "long_name": "spectral mode m"})
    if isinstance(spectra, xr.Dataset):
        given_convention = spectra.attrs.get("spectra_convention", SPECTRA_CONVENTION)
        if given_convention != SPECTRA_CONVENTION:
            raise ValueError(
                f"spectra follow the convention {given_convention!r}, not this version's "
                f"{SPECTRA_CONVENTION!r}"
            )
    if n_modes >= 1:
        variant_coord, counts = _vector_counts(n_modes)
        coords["spectrum_variant"] = variant_coord
        data_vars["n_vectors"] = counts

    if dphi_max is not None:
        dphi = np.asarray(dphi_max, dtype=float)
        if dphi.shape != (n_t,):
            raise ValueError(f"dphi_max must have shape ({n_t},) like t_star, got {dphi.shape}")
        data_vars["dphi_max"] = (("t_star",), dphi, {})

    for name, (_dims, _values, var_attrs) in data_vars.items():
        var_attrs.setdefault("units", _DEFAULT_UNITS.get(name, "1"))
        if name in _LONG_NAMES:
            var_attrs.setdefault("long_name", _LONG_NAMES[name])

    params = netcdf_attrs(dict(attrs))
    versions = {k: v for k, v in software_versions().items() if k not in params}
    all_attrs = {
        **params,
        **versions,
        "spectra_convention": SPECTRA_CONVENTION,
        "spectra_variants": " ".join(_spectra.VARIANTS),
    }
    ds = xr.Dataset(data_vars=data_vars, coords=coords, attrs=all_attrs)
    problems = validate_run(ds)
    if problems:
        lines = "\n".join(f"  - {p}" for p in problems)
        raise ValueError(f"run_dataset: the run does not meet the contract:\n{lines}")
    return ds


def _vector_counts(n_modes: int) -> tuple[tuple, tuple]:
    """The coordinate ``spectrum_variant`` and the variable ``n_vectors`` (vectors per mode)."""
    counts = _spectra.shell_counts(n_modes)
    variants = list(_spectra.VARIANTS)
    coord = (
        "spectrum_variant",
        np.array(variants),
        {"long_name": "definition of a spectral mode (hcsflow.spectra.VARIANTS)"},
    )
    variable = (
        ("spectrum_variant", "mode"),
        np.stack([counts[v] for v in variants]).astype(np.int64),
        {"units": "1", "long_name": "integer vectors n (both signs) in each mode"},
    )
    return coord, variable


def file_variants(ds: xr.Dataset) -> tuple[str, ...]:
    """The spectrum variants a run holds (its ``spectra_variants`` attribute)."""
    return tuple(str(ds.attrs.get("spectra_variants", "")).split())


def run_label(ds: xr.Dataset) -> str:
    """``box_length=..., replicate=...`` of a run, for messages."""

    def shown(key: str) -> str:
        value = ds.attrs.get(key)
        return f"{value:g}" if _is_real(value) else repr(value)

    return f"box_length={shown('box_length')}, replicate={shown('replicate')}"


def check_variant(runs: Iterable[xr.Dataset], variant: str) -> None:
    """ValueError naming the runs that lack spectrum ``variant`` (files converted from the
    earlier layout have no ``floor`` variant), and what to do about it."""
    runs = list(runs)
    lacking = [run_label(r) for r in runs if variant not in file_variants(r)]
    if lacking:
        raise ValueError(
            f"spectrum {variant!r} is not in {len(lacking)} run(s) ({'; '.join(lacking)}): "
            "they were converted from files written before the shell sums, which did not record "
            "it; rerun them (delete the files and run the workflow again), or choose one of "
            f"{list(file_variants(runs[0]))}"
        )


def validate_run(ds: xr.Dataset) -> list[str]:
    """Every way ``ds`` departs from the run-output contract; an empty list when it conforms.

    Checks: coordinates ``t_star`` (1-D, finite, strictly increasing, units ``d/sqrt(T0)``, reaching
    the ``t_end`` attribute) and ``mode`` (exactly ``1..n_modes``, ``n_modes >= 2``); every variable
    of :data:`REQUIRED_VARIABLES` present with the right dimensions and a ``units`` attribute;
    ``T_ratio`` finite and positive; spectra finite and non-negative; ``dphi_max`` present for grid
    methods, finite and non-negative where present; every attribute of :data:`REQUIRED_ATTRS`
    present, of the right type and in range; at least one ``version_*`` attribute.
    """
    problems: list[str] = []
    attrs = ds.attrs

    # --- coordinates ------------------------------------------------------------------------
    t: np.ndarray | None = None
    if "t_star" not in ds.coords:
        problems.append("missing coordinate 't_star'")
    else:
        tc = ds["t_star"]
        if tc.dims != ("t_star",):
            problems.append(f"coordinate 't_star' must have dims ('t_star',), got {tc.dims}")
        else:
            t = np.asarray(tc.values, dtype=float)
            if t.size < 2:
                problems.append(f"t_star has {t.size} output time(s); at least 2 are needed")
            if not np.all(np.isfinite(t)):
                problems.append(f"t_star has {int(np.sum(~np.isfinite(t)))} non-finite value(s)")
            elif t.size >= 2 and not np.all(np.diff(t) > 0):
                bad = int(np.argmax(~(np.diff(t) > 0)))
                problems.append(
                    f"t_star is not strictly increasing (t_star[{bad}] = {t[bad]:g} >= "
                    f"t_star[{bad + 1}] = {t[bad + 1]:g})"
                )
        if tc.attrs.get("units") != T_STAR_UNITS:
            problems.append(
                f"coordinate 't_star' must have units {T_STAR_UNITS!r}, "
                f"got {tc.attrs.get('units')!r}"
            )

    if "mode" not in ds.coords:
        problems.append("missing coordinate 'mode'")
    else:
        modes = np.asarray(ds["mode"].values)
        if modes.ndim != 1 or modes.size < 2:
            problems.append(f"coordinate 'mode' must be 1-D with at least 2 modes, got {modes}")
        elif not np.array_equal(modes, np.arange(1, modes.size + 1)):
            problems.append(f"coordinate 'mode' must be 1..{modes.size}, got {modes.tolist()}")

    # --- variables --------------------------------------------------------------------------
    method = attrs.get("method")
    convention = attrs.get("spectra_convention")
    variants = file_variants(ds)
    if convention is None:
        problems.append(
            "no attribute 'spectra_convention': the file was written before the spectra became "
            "shell sums (its R and P are shell averages); read it with hcsflow.output.read_run "
            "(every hcsflow command does), which converts it exactly"
        )
    elif convention != SPECTRA_CONVENTION:
        problems.append(
            f"attribute 'spectra_convention' = {convention!r} is not {SPECTRA_CONVENTION!r}"
        )
    unknown = [v for v in variants if v not in _spectra.VARIANTS]
    if unknown or "sum" not in variants:
        problems.append(
            f"attribute 'spectra_variants' = {attrs.get('spectra_variants')!r} must list 'sum' "
            f"and only names of {list(_spectra.VARIANTS)}"
        )
    spectrum_names = [n for v in variants if v in VARIANT_VARIABLES for n in VARIANT_VARIABLES[v]]
    required = ["T_ratio", *spectrum_names, "n_vectors"]
    by_method = BACKENDS[method].criterion.required_variables if method in BACKENDS else ()
    for name in (*required, *by_method):
        if name not in ds.data_vars:
            why = f" (required for method {method!r})" if name in by_method else ""
            problems.append(f"missing variable {name!r}{why}")
    for name in ("T_ratio", *spectrum_names, "dphi_max"):
        if name not in ds.data_vars:
            continue
        var = ds[name]
        want = ("t_star",) if name in ("T_ratio", "dphi_max") else ("t_star", "mode")
        if var.dims != want:
            problems.append(f"variable {name!r} must have dims {want}, got {var.dims}")
            continue
        if "units" not in var.attrs:
            problems.append(f"variable {name!r} has no 'units' attribute")
        values = np.asarray(var.values, dtype=float)
        n_bad = int(np.sum(~np.isfinite(values)))
        if n_bad:
            problems.append(f"variable {name!r} has {n_bad} NaN/inf value(s)")
        if name == "T_ratio":
            if np.any(values[np.isfinite(values)] <= 0):
                problems.append("variable 'T_ratio' has values <= 0 (T/T0 must be positive)")
        elif np.any(values[np.isfinite(values)] < 0):
            problems.append(f"variable {name!r} has negative values (it must be >= 0)")

    # --- attributes -------------------------------------------------------------------------
    for key in REQUIRED_ATTRS:
        if key not in attrs:
            problems.append(f"missing attribute {key!r}")
    if "method" in attrs and method not in BACKENDS:
        problems.append(f"attribute 'method' = {method!r} is not one of {list(BACKENDS)}")
    for key, (low, high, low_inc, high_inc) in _ATTR_RANGES.items():
        if key not in attrs:
            continue
        value = attrs[key]
        if not _is_real(value):
            problems.append(f"attribute {key!r} = {value!r} must be a real number")
        elif not _in_range(float(value), low, high, low_inc, high_inc):
            problems.append(
                f"attribute {key!r} = {value!r} is outside "
                f"{_range_text(low, high, low_inc, high_inc)}"
            )
    for key in ("seed", "replicate"):
        if key in attrs:
            value = attrs[key]
            if not _is_integer(value) or int(value) < 0:
                problems.append(f"attribute {key!r} = {value!r} must be an integer >= 0")
    if not any(str(k).startswith("version_") for k in attrs):
        problems.append("no software-version attribute ('version_*')")

    t_end = attrs.get("t_end")
    if t is not None and t.size and np.all(np.isfinite(t)) and _is_real(t_end):
        if t[-1] < float(t_end) * (1.0 - T_END_RTOL):
            problems.append(f"t_star ends at {t[-1]:g}, before the run's t_end = {float(t_end):g}")
    return problems


#: The spectrum variables of run files written before :data:`SPECTRA_CONVENTION`, all averages.
LEGACY_SPECTRUM_VARIABLES: tuple[str, ...] = (
    *_spectra.QUANTITIES,
    *(f"{q}_axis" for q in _spectra.QUANTITIES),
)


def convert_legacy_spectra(ds: xr.Dataset) -> xr.Dataset:
    """A run file of the earlier layout (shell and axis *averages*) in this layout, exactly.

    The earlier ``R``, ``P``, ``P_long``, ``P_trans`` were averages over ``round(|n|) = m`` and
    become the ``average`` variant; the shell sums are ``average x n_vectors`` (18, 62, 98, ...);
    the axis variant was the average over 6 vectors, so its sum is 6 times it. The ``floor``
    binning was not recorded and is not made up: ``spectra_variants`` lists the variants that
    exist, and ``spectra_converted_from`` says what was done.

    Raises ValueError (saying why, and that rerunning the run gives a file of this layout) when
    ``ds`` is not a run file of the earlier layout.
    """
    rerun = "rerun it (delete the file and run the workflow again) to get a file of this layout"
    missing = [n for n in LEGACY_SPECTRUM_VARIABLES if n not in ds.data_vars]
    if missing:
        raise ValueError(
            f"no attribute 'spectra_convention' and not the earlier layout either (missing "
            f"{missing}); {rerun}"
        )
    if "mode" not in ds.coords:
        raise ValueError(f"no coordinate 'mode'; {rerun}")
    n_modes = int(ds.sizes["mode"])
    counts = _spectra.shell_counts(n_modes)
    for name in LEGACY_SPECTRUM_VARIABLES:
        definition = str(ds[name].attrs.get("definition", "average"))
        if "average" not in definition:
            raise ValueError(
                f"variable {name!r} has definition {definition!r}, not an average: an earlier "
                f"layout cannot be converted safely; {rerun}"
            )
    if "n_vectors" in ds.data_vars:
        stored = np.asarray(ds["n_vectors"].values).reshape(-1, n_modes)
        if not np.all(stored == counts["average"]):
            raise ValueError(
                f"its n_vectors {stored[0].tolist()} are not the round(|n|) = m shell counts "
                f"{counts['average'].tolist()}; {rerun}"
            )
        ds = ds.drop_vars("n_vectors")
    out = ds.copy()
    scale = {"sum": counts["sum"], "average": np.ones(n_modes), "axis": np.full(n_modes, 6.0)}
    for quantity in _spectra.QUANTITIES:
        for variant, factor in scale.items():
            source = quantity + ("_axis" if variant == "axis" else "")
            name = _spectra.spectrum_name(quantity, variant)
            values = ds[source].transpose("t_star", "mode").values * factor[None, :]
            out[name] = (
                ("t_star", "mode"),
                values,
                {
                    "units": _DEFAULT_UNITS[name],
                    "long_name": _LONG_NAMES[name],
                    "definition": _spectra.variant_definition(variant),
                },
            )
    variant_coord, n_vectors = _vector_counts(n_modes)
    out = out.assign_coords(spectrum_variant=variant_coord)
    out["n_vectors"] = n_vectors
    out.attrs.update(
        spectra_convention=SPECTRA_CONVENTION,
        spectra_variants="sum average axis",
        spectra_converted_from=(
            "shell and axis averages of a run file written before the shell sums: "
            "average = the stored R, P, P_long, P_trans; sum = average x n_vectors; "
            "axis = 6 x the stored *_axis averages; no floor variant (not recorded)"
        ),
    )
    return out


def write_run(ds: xr.Dataset, path: str | os.PathLike[str]) -> Path:
    """Validate ``ds`` and write it to ``path`` as netCDF-4, atomically.

    The file appears at ``path`` only once it is complete; on any error (or a killed job) the target
    is left as it was. Raises :class:`RunFileError` naming the target and every problem when ``ds``
    does not meet the contract (nothing is written then). Returns the path written.
    """
    target = Path(path)
    problems = validate_run(ds)
    if problems:
        raise RunFileError(target, problems)
    return write_netcdf(ds, target)


def read_run(path: str | os.PathLike[str]) -> xr.Dataset:
    """Read one run file into memory and check it against the contract.

    A file written before the shell sums is converted on reading (:func:`convert_legacy_spectra`).

    Raises
    ------
    FileNotFoundError
        When ``path`` does not exist.
    RunFileError
        Naming the file and listing every problem (missing variables, attributes, ...), or saying
        that the file is not readable netCDF.
    """
    source = Path(path)
    try:
        ds = load_netcdf(source, "run")
    except UnreadableNetcdf as err:
        raise RunFileError(source, [f"not a readable netCDF file: {err.reason}"]) from None
    if "spectra_convention" not in ds.attrs:
        try:
            ds = convert_legacy_spectra(ds)
        except ValueError as err:
            raise RunFileError(source, [str(err)]) from None
    problems = validate_run(ds)
    if problems:
        raise RunFileError(source, problems)
    return ds


_GLOB_CHARS = frozenset("*?[")


def run_paths(items: Iterable[str | os.PathLike[str]]) -> tuple[list[Path], list[Path]]:
    """The run files named by ``items``: files, directories (every ``*.nc`` below them) or glob
    patterns (``**`` allowed), in the order given (a directory's or pattern's files sorted).

    Returns ``(runs, skipped)``: final states (``*.final.nc``, written beside every run file)
    are not run files and go to ``skipped``. A name that is neither a file, a directory nor a
    pattern with a match raises FileNotFoundError naming it.
    """
    found: list[Path] = []
    for item in items:
        path = Path(item)
        if path.is_dir():
            found += sorted(path.rglob("*.nc"))
        elif path.exists():
            found.append(path)
        elif _GLOB_CHARS & set(str(item)):
            matches = sorted(Path(m) for m in glob.glob(str(item), recursive=True))
            if not matches:
                raise FileNotFoundError(f"no file matches {str(item)!r}")
            found += [m for m in matches if m.is_file()]
        else:
            raise FileNotFoundError(f"no such run file or directory: {str(item)!r}")
    runs = [p for p in found if not p.name.endswith(FINAL_STATE_SUFFIX)]
    skipped = [p for p in found if p.name.endswith(FINAL_STATE_SUFFIX)]
    if not runs:
        raise FileNotFoundError("no run files among " + ", ".join(repr(str(i)) for i in items)
                                + (f" ({len(skipped)} final state(s) only)" if skipped else ""))
    return runs, skipped


def open_runs(paths: Iterable[str | os.PathLike[str]]) -> list[xr.Dataset]:
    """Read several run files (:func:`read_run`), in the order given.

    Every file is checked before anything is raised: a :class:`RunFileError` lists the problems of
    every bad file, each prefixed with its path.
    """
    runs: list[xr.Dataset] = []
    failures: list[str] = []
    n_bad = 0
    n_files = 0
    for path in paths:
        n_files += 1
        try:
            runs.append(read_run(path))
        except RunFileError as err:
            n_bad += 1
            failures.extend(f"{err.path}: {p}" for p in err.problems)
        except FileNotFoundError as err:
            n_bad += 1
            failures.append(f"{path}: {err}")
    if failures:
        raise RunFileError(f"{n_bad} of {n_files} run files", failures)
    return runs
