"""The file names of a study's tables (:func:`hcsflow.criteria.tables.study_table`), which the
workflow's rules, the reduction and comparison scripts and the committed paper-scale folders
share."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hcsflow.criteria.tables import STUDY_TABLES, study_table

ROOT = Path(__file__).resolve().parents[2]
FOLDERS = sorted(p.parent for p in (ROOT / "docs" / "paper-scale").glob("*/provenance_*.json"))


@pytest.mark.parametrize("role, name", [("summary", "s_critical_size.csv"),
                                        ("sizes", "s_stability.csv"),
                                        ("time", "s_critical_size_time.csv")])
def test_study_table_names(role: str, name: str) -> None:
    assert study_table("s", role) == name


def test_study_table_unknown_role_names_the_allowed_ones() -> None:
    with pytest.raises(ValueError, match="'replicates'.*'sizes', 'summary', 'time'"):
        study_table("s", "replicates")


@pytest.mark.parametrize("folder", FOLDERS, ids=lambda p: p.name)
def test_every_reduced_study_has_its_three_tables(folder: Path) -> None:
    """Each study a committed reduction lists has all three tables under the shared names
    (what ``reduce_paper_scale.py --only`` and ``compare_paper_scale.py`` look for)."""
    studies = json.loads(next(folder.glob("provenance_*.json")).read_text())["studies"]
    assert studies
    missing = [study_table(s, role) for s in studies for role in STUDY_TABLES
               if not (folder / "tables" / study_table(s, role)).is_file()]
    assert not missing
