"""The last state of a run, for the 3D pictures and ParaView: particles or a solids field.

Every backend writes it beside its run file (:func:`final_state_path`: ``<run>.final.nc``),
before the run file, so a run file that exists always has its final state. Two kinds:

- ``particles`` (DNS, CFD-DEM): ``position`` (particle, xyz) in ``d``, ``velocity`` in
  ``sqrt(T0)``;
- ``field`` (KT-TFM): ``phi`` (x, y, z), the solids fraction of cell ``[i, j, k]`` centred at
  ``((i + 1/2) h, (j + 1/2) h, (k + 1/2) h)``, ``h = box_length / n``, and ``velocity``
  (xyz, x, y, z) the solids velocity in ``sqrt(T0)``.

Attributes: ``kind``, ``box_length`` (``d``), ``t_star`` of the state, and the run's
parameters (method, phi, restitution, re_t0, box_length, replicate, ...).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from hcsflow._atomic import write_netcdf
from hcsflow._checks import load_netcdf
from hcsflow.provenance import netcdf_attrs, software_versions

KINDS: tuple[str, ...] = ("particles", "field")
_XYZ = ("x", "y", "z")


#: The end of a final state's name, beside its run file.
FINAL_STATE_SUFFIX = ".final.nc"


def final_state_path(out: str | os.PathLike[str]) -> Path:
    """Where the final state of the run writing ``out`` goes: ``<stem>.final.nc`` beside it."""
    out = Path(out)
    return out.with_name(out.stem + FINAL_STATE_SUFFIX)


def _attrs(kind: str, box_length: float, t_star: float, attrs: Mapping[str, Any]) -> dict:
    return {**netcdf_attrs(dict(attrs)), "kind": kind, "box_length": float(box_length),
            "t_star": float(t_star), **software_versions()}


def particle_state(positions: np.ndarray, velocities: np.ndarray, box_length: float,
                   t_star: float, attrs: Mapping[str, Any]) -> xr.Dataset:
    """A ``particles`` state: positions (wrapped into ``[0, L)``, units ``d``), velocities."""
    pos = np.mod(np.asarray(positions, dtype=float), float(box_length))
    vel = np.asarray(velocities, dtype=float)
    if pos.ndim != 2 or pos.shape[1] != 3 or vel.shape != pos.shape:
        raise ValueError(f"positions and velocities must be (N, 3), got {pos.shape} and "
                         f"{vel.shape}")
    return xr.Dataset(
        {"position": (("particle", "xyz"), pos, {"units": "d", "long_name": "centre"}),
         "velocity": (("particle", "xyz"), vel, {"units": "sqrt(T0)"})},
        coords={"xyz": ("xyz", list(_XYZ))},
        attrs=_attrs("particles", box_length, t_star, attrs))


def field_state(phi: np.ndarray, velocity: np.ndarray, box_length: float, t_star: float,
                attrs: Mapping[str, Any]) -> xr.Dataset:
    """A ``field`` state: cell solids fraction ``phi`` (n, n, n), velocity (3, n, n, n)."""
    phi = np.asarray(phi, dtype=float)
    vel = np.asarray(velocity, dtype=float)
    if phi.ndim != 3 or vel.shape != (3, *phi.shape):
        raise ValueError(f"phi must be (n, n, n) and velocity (3, n, n, n), got {phi.shape} and "
                         f"{vel.shape}")
    n = phi.shape[0]
    centres = (np.arange(n) + 0.5) * float(box_length) / n
    return xr.Dataset(
        {"phi": (("x", "y", "z"), phi, {"units": "1", "long_name": "solids fraction"}),
         "velocity": (("xyz", "x", "y", "z"), vel, {"units": "sqrt(T0)"})},
        coords={"x": ("x", centres, {"units": "d"}), "y": ("y", centres, {"units": "d"}),
                "z": ("z", centres, {"units": "d"}), "xyz": ("xyz", list(_XYZ))},
        attrs={**_attrs("field", box_length, t_star, attrs), "cell_size": box_length / n})


def write_state(ds: xr.Dataset, path: str | os.PathLike[str]) -> Path:
    """Write a state atomically; returns the path."""
    if ds.attrs.get("kind") not in KINDS:
        raise ValueError(f"state kind {ds.attrs.get('kind')!r} is not one of {list(KINDS)}")
    return write_netcdf(ds, path)


def read_state(path: str | os.PathLike[str]) -> xr.Dataset:
    """Read a state file (loaded). FileNotFoundError if there is none; ValueError naming the
    file if it is not readable netCDF (truncated, corrupted) or not a final state (its kind,
    variables, a positive ``box_length``)."""
    file = Path(path)
    ds = load_netcdf(file, "final-state")
    kind = ds.attrs.get("kind")
    need = {"particles": ("position", "velocity"), "field": ("phi", "velocity")}.get(kind)
    if need is None or any(name not in ds for name in need):
        raise ValueError(f"{str(file)!r} is not a final-state file (kind {kind!r}; a "
                         "'particles' state holds position and velocity, a 'field' state phi "
                         "and velocity)")
    box = ds.attrs.get("box_length")
    if isinstance(box, (bool, np.bool_)) or not isinstance(box, (int, float, np.number)) \
            or not (math.isfinite(float(box)) and float(box) > 0):
        raise ValueError(f"final-state file {str(file)!r}: attribute box_length = {box!r} must "
                         "be a finite number > 0")
    for name in need:
        n_bad = int(np.sum(~np.isfinite(ds[name].values)))
        if n_bad:
            raise ValueError(f"final-state file {str(file)!r}: variable {name!r} has {n_bad} "
                             "NaN or infinite value(s)")
    return ds
