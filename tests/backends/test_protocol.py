"""Adding a method is implementing one protocol, one registry entry and one schema section.

A toy method (its particles stay in their shared initial state, and T/T0 follows Haff's law)
joins through exactly those three, and the config, the command line, the run-output contract
and the criteria take it up with no other change.
"""

from __future__ import annotations

import argparse
import copy
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import xarray as xr

from hcsflow import config
from hcsflow.backends import BACKENDS
from hcsflow.backends.base import Backend, Estimate
from hcsflow.case import RunCase
from hcsflow.criteria import RatioCriterion, assess
from hcsflow.settings import settings_type

TOY_SECTION = {
    "description": "Settings of the toy method.",
    "type": "object",
    "additionalProperties": False,
    "default": {},
    "properties": {
        "output_interval": {"description": "t* between outputs.", "type": "number",
                            "exclusiveMinimum": 0, "default": 1.0},
        "haff_rate": {"description": "A of Haff's law y = (1 + A t*/2)^-2.", "type": "number",
                      "minimum": 0, "default": 0.5},
    },
}


class ToyBackend:
    """Particles frozen in their initial state; T/T0 = (1 + A t*/2)^-2."""

    name = "toy"
    title = "toy method: the initial state, frozen"
    criterion = RatioCriterion(paper_rules={"time_rule": "by_t_end", "replicate_rule": "any"},
                               error_convention="symmetric")

    def __init__(self) -> None:
        self.settings_type = settings_type("toy", "ToySettings", "Settings of the toy method.")
        self.runs: list[str] = []

    paper_setup = "not in the paper"
    state_kind = "particles"

    def resolution(self, settings: Any) -> str:
        return "no grid"

    def check(self, case: RunCase, settings: Any) -> None:
        return None

    def estimate(self, case: RunCase, settings: Any) -> Estimate:
        return Estimate(seconds=1.0, mem_mb=100)

    def add_run_options(self, parser: argparse.ArgumentParser) -> tuple[str, ...]:
        return ()

    def run(self, case: RunCase, settings: Any, initial: Any, out: Any, *,
            threads: int = 1) -> None:
        from hcsflow.initial import initial_state_dataset
        from hcsflow.output import run_dataset, write_run
        from hcsflow.snapshot import final_state_path, particle_state, write_state
        from hcsflow.spectra import particle_spectra_dataset

        state = initial_state_dataset(case.phi, case.box_length, case.seed, case.replicate)
        spectra = particle_spectra_dataset(state["position"].values, state["velocity"].values,
                                           case.box_length)
        t = np.arange(0.0, case.t_end + 1e-9, settings.output_interval)
        frames = xr.concat([spectra] * t.size, dim="t_star").drop_vars("k")
        attrs = {"method": self.name, "phi": case.phi, "restitution": case.restitution,
                 "re_t0": case.re_t0, "rho_star": case.rho_star, "box_length": case.box_length,
                 "seed": case.seed, "replicate": case.replicate, "t_end": case.t_end,
                 "toy": settings.as_dict()}
        temperature = (1.0 + settings.haff_rate * t / 2.0) ** -2
        write_state(particle_state(state["position"].values, state["velocity"].values,
                                   case.box_length, float(t[-1]), attrs), final_state_path(out))
        write_run(run_dataset(t, temperature, frames, attrs=attrs), out)
        self.runs.append(str(out))

    def register_cli(self, validate: Any, bench: Any) -> None:
        return None


@pytest.fixture()
def toy(monkeypatch: pytest.MonkeyPatch):
    """The toy method with its schema section, registered for one test."""
    from hcsflow import schema as schema_module

    schema = copy.deepcopy(schema_module.load_schema())
    schema["properties"]["toy"] = TOY_SECTION
    # the config reads the schema through its own name and the value checks through theirs
    monkeypatch.setattr(config, "load_schema", lambda path=None: schema)
    monkeypatch.setattr(schema_module, "load_schema", lambda path=None: schema)
    with BACKENDS.added(ToyBackend()) as backend:
        yield backend
    assert "toy" not in BACKENDS


def test_the_toy_meets_the_protocol(toy: ToyBackend) -> None:
    assert isinstance(toy, Backend)
    assert list(BACKENDS)[-1] == "toy" and BACKENDS["toy"] is toy
    assert toy.settings_type().haff_rate == 0.5
    with pytest.raises(config.ConfigError, match=r"toy.haff_rate = -1.0 is not allowed"):
        toy.settings_type(haff_rate=-1)


def test_config_takes_the_toy_and_its_paper_rule(toy: ToyBackend) -> None:
    cfg = config.prepare_config({
        "studies": [{"name": "t", "method": "toy", "phi": 0.2, "restitution": 0.9,
                     "re_t0": 5, "box_length": [6, 8], "t_end": 4}],
        "toy": {"haff_rate": 0.25},
    })
    assert cfg["toy"] == {"output_interval": 1.0, "haff_rate": 0.25}
    assert cfg["criteria"]["toy"] == {"time_rule": "by_t_end", "replicate_rule": "any"}
    assert cfg["studies"][0]["criteria"]["replicate_rule"] == "any"
    with pytest.raises(config.ConfigError, match="toy.*output_interval"):
        config.prepare_config({"toy": {"output_interval": 0}})


def test_the_command_line_runs_the_toy_and_the_criteria_judge_it(toy: ToyBackend,
                                                                   tmp_path: Path) -> None:
    from hcsflow.cli import main
    from hcsflow.output import open_runs
    from hcsflow.run import run_spec

    outs = []
    for size in (6.0, 8.0):
        out = tmp_path / f"L{size:g}.nc"
        assert main(["run", "toy", "--phi", "0.2", "--restitution", "0.9", "--box-length",
                     f"{size:g}", "--t-end", "4", "--seed", "5", "--haff-rate", "0.25",
                     "--out", str(out)]) == 0
        outs.append(out)
    spec = run_spec("toy", RunCase(0.2, 0.9, 5.0, 10.0, 4.0, seed=5), {"haff_rate": 0.25})
    assert json.loads(spec)["method"] == "toy"
    assert main(["run-case", "--spec", spec, "--out", str(tmp_path / "L10.nc")]) == 0
    outs.append(tmp_path / "L10.nc")
    assert toy.runs == [str(p) for p in outs]
    runs = open_runs(outs)
    assert runs[0].attrs["toy.haff_rate"] == 0.25
    result = assess(runs, t_end=4.0)
    # A frozen random state never reads unstable; the toy's rule is "any replicate", symmetric.
    assert result.summary["status"] == "all_stable"
    assert result.summary["error_convention"] == "symmetric"
    assert result.summary["replicate_rule"] == "any"
    np.testing.assert_allclose(runs[0]["T_ratio"].values[-1], (1.0 + 0.5) ** -2, rtol=1e-15)


def test_unknown_methods_are_refused_everywhere() -> None:
    with pytest.raises(config.ConfigError, match="'lbm'.*dns.*cfd_dem.*tfm"):
        config.prepare_config({"studies": [{"name": "s", "method": "lbm", "phi": 0.2,
                                            "restitution": 0.9, "re_t0": 5,
                                            "box_length": 6}]})
    with pytest.raises(KeyError, match="lbm"):
        BACKENDS["lbm"]
