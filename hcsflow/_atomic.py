"""Atomic file output: write to a temporary file beside the target, then rename.

A job killed half-way leaves at most a ``.<name>.tmp-*`` file, never a file at the
target path that looks finished. :func:`write_netcdf` is how every netCDF file of the project
is written: atomically and with HDF5 checksums.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], keep_suffix: bool = False) -> Iterator[Path]:
    """Yield a temporary path in the target's directory; rename it onto ``path`` on success.

    On an exception the temporary file is removed and ``path`` is left untouched.
    ``keep_suffix``: the temporary file ends with the target's suffix (``.<stem>.tmp-*<suffix>``,
    for writers that choose the format by it, e.g. VTK's).
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    if keep_suffix:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.stem}.tmp-", suffix=target.suffix,
                                   dir=target.parent)
    else:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.tmp-", dir=target.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.replace(tmp_path, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise


def write_netcdf(ds: Any, path: str | os.PathLike[str],
                 encoding: Mapping[str, Mapping[str, Any]] | None = None) -> Path:
    """Write the xarray Dataset ``ds`` as netCDF-4 at ``path``, atomically (:func:`atomic_path`),
    every variable and coordinate with HDF5's fletcher32 checksum, so that a changed byte of its
    data is a read error naming the file (:func:`hcsflow._checks.load_netcdf`), not silently
    wrong numbers or a crash of the HDF5 library. ``encoding``: further per-variable settings
    (e.g. ``{"x": {"_FillValue": None}}``), merged with the checksum. Returns the path."""
    names = [*ds.data_vars, *ds.coords]
    full = {name: {"fletcher32": True, **dict((encoding or {}).get(name, {}))} for name in names}
    target = Path(path)
    with atomic_path(target) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4", format="NETCDF4", encoding=full)
    return target
