"""The shared initial particle state of a (case, replicate): the file every method reads.

Every method (DNS, CFD-DEM, KT-TFM) starts from the same particle state (paper, Setup): the
random state of :mod:`hcsflow.placement` for ``replicate_seed(seed, replicate)``, kept as a
netCDF file (:func:`initial_state_dataset`, :func:`write_initial_state`,
:func:`read_initial_state`). Positions are in units of the particle diameter ``d``, velocities
in ``sqrt(T0)``. :func:`load_state` is how every backend gets the state of its case: from the
shared file, checked against the case, or generated from the case's seed and replicate.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from hcsflow._atomic import write_netcdf
from hcsflow._checks import load_netcdf
from hcsflow.placement import (
    PLACEMENT,
    check_box_length,
    check_nonnegative_int,
    check_phi,
    random_state,
    realised_phi,
    replicate_seed,
)
from hcsflow.provenance import netcdf_attrs, software_versions

REQUIRED_ATTRS: tuple[str, ...] = (
    "phi",
    "phi_realised",
    "box_length",
    "n_particles",
    "seed",
    "replicate",
    "replicate_seed",
    "temperature",
    "placement",
)
"""Attributes every initial-state file carries (checked by :func:`read_initial_state`)."""

REQUIRED_VARIABLES: tuple[str, ...] = ("position", "velocity")
"""Variables every initial-state file carries, each with dims ``(particle, xyz)``."""

#: The names of the three Cartesian components (the ``xyz`` coordinate of a state).
XYZ = ("x", "y", "z")


def add_extra_attrs(attrs: dict, extra_attrs: dict, what: str) -> None:
    """Add software versions and the caller's (flattened) attributes to ``attrs``, in place.

    A caller's attribute may not replace a reserved one of the dataset (``what`` names it).
    """
    extra = netcdf_attrs(extra_attrs)
    clash = sorted(set(extra) & set(attrs))
    if clash:
        raise ValueError(f"extra_attrs {clash} clash with reserved {what} attributes")
    attrs.update(software_versions())
    attrs.update(extra)


def initial_state_dataset(
    phi: float,
    box_length: float,
    seed: int,
    replicate: int = 0,
    **extra_attrs: Any,
) -> xr.Dataset:
    """Initial particle state of replicate ``replicate`` of a case, as an xarray Dataset.

    ``seed`` is the study seed: the state is ``random_state(phi, box_length,
    replicate_seed(seed, replicate))``. Dims ``particle`` and ``xyz`` (coordinate values
    ``"x", "y", "z"``); variables ``position`` (units ``d``) and ``velocity`` (units
    ``sqrt(T0)``). Attributes: ``phi`` (requested), ``phi_realised = N (pi/6)/L^3``,
    ``box_length``, ``n_particles``, ``seed``, ``replicate``, ``replicate_seed``,
    ``temperature`` (= 1), ``placement``, ``min_separation`` (= 1 d), the seed and stream
    conventions, software versions, and ``extra_attrs`` (flattened by
    :func:`hcsflow.provenance.netcdf_attrs`; they must not reuse these names).
    """
    phi = check_phi(phi)
    box_length = check_box_length(box_length)
    seed = check_nonnegative_int("seed", seed)
    replicate = check_nonnegative_int("replicate", replicate)
    seed_k = replicate_seed(seed, replicate)
    positions, velocities = random_state(phi, box_length, seed_k)
    n = positions.shape[0]
    attrs: dict[str, Any] = {
        "title": "hcsflow initial particle state",
        "phi": phi,
        "phi_realised": realised_phi(n, box_length),
        "box_length": box_length,
        "n_particles": n,
        "seed": seed,
        "replicate": replicate,
        "replicate_seed": seed_k,
        "temperature": 1.0,
        "placement": PLACEMENT,
        "particle_diameter": 1.0,
        "min_separation": 1.0,
        "boundary": "periodic in x, y, z",
        "seed_convention": (
            "replicate_seed = SeedSequence(seed, spawn_key=(replicate,))"
            ".generate_state(1, uint32)[0]"
        ),
        "random_streams": (
            "positions: Generator(PCG64(SeedSequence(replicate_seed, spawn_key=(0,)))).random, "
            "candidates accepted in order; velocities: Generator(PCG64(SeedSequence("
            "replicate_seed, spawn_key=(1,)))).standard_normal, shifted to zero mean and "
            "scaled to T = 1"
        ),
    }
    add_extra_attrs(attrs, extra_attrs, "initial-state")
    return xr.Dataset(
        data_vars={
            "position": (
                ("particle", "xyz"),
                positions,
                {"long_name": "particle centre position", "units": "d"},
            ),
            "velocity": (
                ("particle", "xyz"),
                velocities,
                {"long_name": "particle velocity", "units": "sqrt(T0)"},
            ),
        },
        coords={
            "particle": ("particle", np.arange(n, dtype=np.int64), {"long_name": "particle index"}),
            "xyz": ("xyz", np.array(XYZ), {"long_name": "Cartesian component"}),
        },
        attrs=attrs,
    )


def _check_initial_state(ds: xr.Dataset, source: str) -> None:
    missing_vars = [name for name in REQUIRED_VARIABLES if name not in ds.variables]
    missing_attrs = [name for name in REQUIRED_ATTRS if name not in ds.attrs]
    if missing_vars or missing_attrs:
        raise ValueError(
            f"{source} is not a complete initial state: missing variables {missing_vars}, "
            f"missing attributes {missing_attrs} (required variables {list(REQUIRED_VARIABLES)}, "
            f"attributes {list(REQUIRED_ATTRS)})"
        )
    for name in ("phi", "phi_realised", "box_length", "temperature"):
        value = ds.attrs[name]
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)) \
                or not math.isfinite(float(value)):
            raise ValueError(f"{source}: attribute {name} = {value!r} must be a finite number")
    for name in ("n_particles", "seed", "replicate", "replicate_seed"):
        value = ds.attrs[name]
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) \
                or value < 0:
            raise ValueError(f"{source}: attribute {name} = {value!r} must be an integer >= 0")
    for name in REQUIRED_VARIABLES:
        var = ds[name]
        if var.dims != ("particle", "xyz") or var.shape[1] != 3:
            raise ValueError(
                f"{source}: variable {name!r} has dims {var.dims} and shape {var.shape}; "
                "expected dims ('particle', 'xyz') with 3 components"
            )
        if var.dtype != np.float64:
            raise ValueError(f"{source}: variable {name!r} has dtype {var.dtype}; expected float64")
        n_bad = int(np.sum(~np.isfinite(var.values)))
        if n_bad:
            raise ValueError(f"{source}: variable {name!r} has {n_bad} NaN or infinite value(s)")
    if int(ds.attrs["n_particles"]) != ds.sizes["particle"]:
        raise ValueError(
            f"{source}: attribute n_particles = {ds.attrs['n_particles']} does not match the "
            f"{ds.sizes['particle']} particles stored"
        )


def write_initial_state(ds: xr.Dataset, path: str | os.PathLike[str]) -> Path:
    """Write an initial-state Dataset to netCDF-4 at ``path`` atomically; return the path.

    The Dataset is checked as by :func:`read_initial_state` first; floats are stored as
    float64 without fill values, so reading the file back is bit-identical.
    """
    _check_initial_state(ds, "dataset to write")
    target = Path(path)
    encoding = {name: {"_FillValue": None} for name in REQUIRED_VARIABLES}
    return write_netcdf(ds, target, encoding)


def read_initial_state(path: str | os.PathLike[str]) -> xr.Dataset:
    """Read an initial-state netCDF file (fully loaded) and check it.

    Raises ``ValueError`` naming the file and what is wrong if it is not readable netCDF
    (truncated, corrupted), a variable in ``REQUIRED_VARIABLES`` or an attribute in
    ``REQUIRED_ATTRS`` is absent or of the wrong type, a variable has the wrong dims or dtype
    or a non-finite value, or ``n_particles`` does not match; ``FileNotFoundError`` if there is
    no file.
    """
    file = Path(path)
    ds = load_netcdf(file, "initial-state")
    _check_initial_state(ds, f"initial-state file {str(file)!r}")
    return ds


def load_state(phi: float, box_length: float, seed: int, replicate: int,
               initial: str | os.PathLike[str] | None) -> tuple[np.ndarray, np.ndarray, str]:
    """Positions (``d``) and velocities (``sqrt(T0)``) of a run's initial state, and its source.

    ``seed`` is the study seed. ``initial``: the shared initial-state file, whose ``phi``,
    ``box_length`` and ``replicate`` must be the run's (ValueError naming the mismatch), or None
    to generate the state of (phi, box_length, seed, replicate) here, the same state that file
    holds. The source is the file's path or ``generated: seed S, replicate K``. Every backend
    gets its initial state here.
    """
    if initial is None:
        ds = initial_state_dataset(phi, box_length, seed, replicate)
        source = f"generated: seed {seed}, replicate {replicate}"
    else:
        ds = read_initial_state(initial)
        source = str(initial)
        for key, want in (("phi", phi), ("box_length", box_length), ("replicate", replicate)):
            got = float(ds.attrs[key])
            if not math.isclose(got, float(want), rel_tol=1e-9):
                raise ValueError(f"initial state {source} has {key} = {got:g}, but the run "
                                 f"asks for {key} = {float(want):g}")
    return (np.asarray(ds["position"].values, dtype=float),
            np.asarray(ds["velocity"].values, dtype=float), source)
