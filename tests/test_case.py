"""The shared physical case (hcsflow.case) and the schema checks of the command lines."""

from __future__ import annotations

import math

import pytest

from hcsflow.backends.cfd_dem.settings import CFDDEMCase
from hcsflow.case import RunCase
from hcsflow.config import ConfigError, check_setting

GOOD = dict(phi=0.2, restitution=0.9, re_t0=5.0, box_length=8.0, t_end=20.0)


@pytest.mark.parametrize("cls", [RunCase, CFDDEMCase])
@pytest.mark.parametrize("key, bad, words", [
    ("phi", 0.6, "phi = 0.6 is not allowed"),
    ("phi", 0.0, "phi = 0.0 is not allowed"),
    ("restitution", 1.2, "restitution = 1.2 is not allowed"),
    ("re_t0", -1.0, "re_t0 = -1.0 is not allowed"),
    ("box_length", math.inf, "box_length = inf must be finite"),
    ("t_end", math.nan, "t_end = nan must be finite"),
    ("rho_star", True, "rho_star = True must be a real number"),
    ("seed", -1, "seed = -1 is out of range"),
    ("replicate", 1.5, "replicate = 1.5 is out of range"),
])
def test_bad_case_values_name_the_field_and_range(cls, key, bad, words):
    with pytest.raises(ConfigError, match=words.replace("(", r"\(").replace(")", r"\)")):
        cls(**{**GOOD, key: bad})


def test_good_case_and_the_granular_flag():
    case = CFDDEMCase(**GOOD, seed=11, replicate=2, granular=True)
    assert isinstance(case, RunCase)
    assert (case.phi, case.seed, case.replicate, case.granular) == (0.2, 11, 2, True)
    assert RunCase(**GOOD).rho_star == 1000.0


@pytest.mark.parametrize("section, key, bad, words", [
    ("dns", "resolution", 3, "an integer in [4, 64]"),
    ("dns", "drift_interval", -1.0, "a number >= 0"),
    ("dns", "velocity_scale", 0.05, "a number in (0, 0.0334]"),
    ("cfd_dem", "dem_substeps", 0, "an integer in [1, 1000]"),
    ("cfd_dem", "cell_size", 0.0, "a number > 0"),
    ("cfd_dem", "coll_fraction", 1.0, "a number in [2, 1000]"),
])
def test_settings_checked_against_the_schema(section, key, bad, words):
    with pytest.raises(ConfigError) as err:
        check_setting(section, key, bad, "--x")
    assert str(err.value) == f"--x = {bad!r} is not allowed: it must be {words}"
    with pytest.raises(KeyError):
        check_setting(section, "no_such_key", 1.0)
