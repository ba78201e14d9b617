"""The criteria's tables written out: per size, per run, per condition, ``L*_c(t*)``, the
onset times and the fractions clustered (each file atomically)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import pandas as pd
import xarray as xr

from hcsflow._atomic import atomic_path, write_netcdf
from hcsflow.criteria import time_dependence
from hcsflow.criteria.options import OPTION_COLUMNS
from hcsflow.criteria.verdicts import assess_tables
from hcsflow.provenance import netcdf_attrs, software_versions

#: The workflow's three tables of a study (``results/tables/<study>_<suffix>.csv``), by role:
#: the verdict and ``L*_c`` per condition, the verdict per size, and ``L*_c(t*)``.
STUDY_TABLES: dict[str, str] = {"summary": "critical_size", "sizes": "stability",
                                "time": "critical_size_time"}


def study_table(study: str, role: str) -> str:
    """The file name of ``study``'s table of ``role`` (a key of :data:`STUDY_TABLES`)."""
    if role not in STUDY_TABLES:
        raise ValueError(f"table role {role!r}: one of {sorted(STUDY_TABLES)}")
    return f"{study}_{STUDY_TABLES[role]}.csv"


def write_tables(
    runs: Sequence[xr.Dataset],
    sizes_csv: str | os.PathLike[str] | None,
    summary_csv: str | os.PathLike[str] | None,
    netcdf: str | os.PathLike[str] | None = None,
    replicates_csv: str | os.PathLike[str] | None = None,
    time_csv: str | os.PathLike[str] | None = None,
    onsets_csv: str | os.PathLike[str] | None = None,
    fractions_csv: str | os.PathLike[str] | None = None,
    *,
    with_fraction: bool = False,
    **options: Any,
) -> pd.DataFrame:
    """:func:`assess_tables` written out, each file atomically (a path of None: not written);
    returns the summary table.

    ``netcdf``: the per-size table as a Dataset along ``row``, the options in its attributes.
    ``time_csv``: ``L*_c(t*)`` (:func:`hcsflow.criteria.time_dependence.
    critical_size_time_table`; ``with_fraction``: the fraction rule's rows too);
    ``onsets_csv``, ``fractions_csv``: the onset times of every run and the Kaplan-Meier
    fractions per size (:func:`hcsflow.criteria.time_dependence.onset_tables`).
    """
    sizes, reps, summary = assess_tables(runs, **options)
    tables: list[tuple[Any, pd.DataFrame]] = [(sizes_csv, sizes), (summary_csv, summary),
                                              (replicates_csv, reps)]
    if time_csv is not None:
        tables.append((time_csv, time_dependence.critical_size_time_table(
            runs, with_fraction=with_fraction, **options)))
    if onsets_csv is not None or fractions_csv is not None:
        onsets, fractions = time_dependence.onset_tables(runs, **options)
        tables += [(onsets_csv, onsets), (fractions_csv, fractions)]
    for path, table in tables:
        if path is not None:
            with atomic_path(path) as tmp:
                table.to_csv(tmp, index=False)
    if netcdf is not None:
        ds = xr.Dataset.from_dataframe(sizes.rename_axis("row"))
        for col in ds.data_vars:
            if ds[col].dtype == object:
                ds[col] = ds[col].astype(str)
        first = summary.iloc[0].to_dict()
        ds.attrs.update(netcdf_attrs({k: first[k] for k in OPTION_COLUMNS}))
        ds.attrs.update({"n_runs": len(runs), **software_versions()})
        write_netcdf(ds, netcdf)
    return summary
