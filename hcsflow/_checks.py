"""Argument checks of the physics modules (:mod:`hcsflow.kinetic.hcst`, :mod:`hcsflow.dem`,
:mod:`hcsflow.units`): each raises ValueError naming the argument and its range; and
:func:`netcdf_file_problem`, the first look of the readers of run, initial and final-state files
at a file (empty, not netCDF, truncated), and :func:`load_netcdf`, the reading they share."""

from __future__ import annotations

import os

import numpy as np
from numpy.typing import ArrayLike, NDArray


def check_phi(phi: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(phi, dtype=float)
    if np.any(~np.isfinite(arr)) or np.any(arr <= 0.0) or np.any(arr >= 1.0):
        raise ValueError(f"phi = {phi!r} is out of range: must be in (0, 1)")
    return arr


def check_restitution(restitution: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(restitution, dtype=float)
    if np.any(~np.isfinite(arr)) or np.any(arr <= 0.0) or np.any(arr > 1.0):
        raise ValueError(f"restitution = {restitution!r} is out of range: must be in (0, 1]")
    return arr


def check_positive(name: str, value: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float)
    if np.any(~(arr > 0.0)) or np.any(~np.isfinite(arr)):
        raise ValueError(f"{name} = {value!r} is out of range: must be > 0 and finite")
    return arr


def scalar_or_array(arr: NDArray[np.float64]) -> float | NDArray[np.float64]:
    return float(arr) if arr.ndim == 0 else arr


_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
_NETCDF3_SIGNATURES = (b"CDF\x01", b"CDF\x02", b"CDF\x05")


def netcdf_file_problem(path: str | os.PathLike[str]) -> str | None:
    """What is wrong with a netCDF file before the netCDF library opens it, or None (the
    readers say "<file> is not a readable netCDF file: <this>").

    Reads only its first bytes: a file that is empty, that is neither netCDF-4 (HDF5) nor
    classic netCDF, or whose HDF5 superblock names an end of file beyond the file's size
    (a truncated file: an interrupted copy or write) is named with what is wrong.
    """
    size = os.path.getsize(path)
    with open(path, "rb") as fh:
        head = fh.read(64)
    if size == 0:
        return "the file is empty (0 bytes)"
    if head.startswith(_NETCDF3_SIGNATURES):
        return None
    if not head.startswith(_HDF5_SIGNATURE):
        return f"it starts with {head[:8]!r}, not a netCDF or HDF5 signature"
    if len(head) < 12:
        return f"truncated: {size} bytes, shorter than an HDF5 superblock"
    version = head[8]
    if version in (0, 1):
        width, base_at = head[13], 24 + (4 if version == 1 else 0)
    elif version in (2, 3):
        width, base_at = head[9], 12
    else:
        return None  # a superblock this check does not know: leave it to the library
    eof_at = base_at + 2 * width
    if width not in (2, 4, 8) or len(head) < eof_at + width:
        return None
    base = int.from_bytes(head[base_at:base_at + width], "little")
    eof = int.from_bytes(head[eof_at:eof_at + width], "little")
    if base + eof > size:
        return f"truncated: the file holds {size} bytes, its HDF5 superblock says {base + eof}"
    return None


class UnreadableNetcdf(ValueError):
    """A netCDF file that cannot be read; ``reason`` says why (without the file's name)."""

    def __init__(self, message: str, reason: str) -> None:
        super().__init__(message)
        self.reason = reason


def load_netcdf(path: str | os.PathLike[str], what: str):  # -> xr.Dataset
    """Open ``path`` with the netCDF library and load it whole.

    FileNotFoundError ``"<what> file '<path>' does not exist"``; :class:`UnreadableNetcdf`
    ``"<what> file '<path>' is not a readable netCDF file: <reason>"`` when
    :func:`netcdf_file_problem` finds something or the library fails (OSError, ValueError,
    AttributeError "Can't open HDF5 attribute", ... for a damaged file; "it is damaged" where
    HDF5 fails to read the data, as a changed byte does against the fletcher32 checksum of
    :func:`hcsflow._atomic.write_netcdf`).
    """
    import xarray as xr

    file = os.fspath(path)
    if not os.path.isfile(file):
        raise FileNotFoundError(f"{what} file {file!r} does not exist")

    def unreadable(reason: object) -> UnreadableNetcdf:
        return UnreadableNetcdf(f"{what} file {file!r} is not a readable netCDF file: {reason}",
                                str(reason))

    problem = netcdf_file_problem(file)
    if problem:
        raise unreadable(problem)
    try:
        with xr.open_dataset(file, engine="netcdf4") as opened:
            return opened.load()
    except Exception as err:  # the netCDF library's error for a damaged file
        if "HDF error" in str(err):
            raise unreadable(f"it is damaged: reading its data failed in HDF5 ({err}), as a "
                             "changed byte does against the fletcher32 checksum every file "
                             "of the project carries") from None
        raise unreadable(err) from None
