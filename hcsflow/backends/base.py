"""The protocol every simulation method implements, and what a backend tells the workflow.

A method is one object, :class:`Backend`, registered once in :data:`hcsflow.backends.BACKENDS`.
The command line (``hcsflow run <method>``, ``hcsflow run-case``), the config (the method's
settings section, its criteria defaults, the checks before any job), the run-output contract
(the variables its criterion needs) and the criteria (:mod:`hcsflow.criteria`) all read it
from there. Adding a method is: implement this protocol, add one line to the registry, add its
settings section to the config schema (``hcsflow/schemas/config.schema.yaml``); see
``CONTRIBUTING.md``.
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from hcsflow.case import RunCase
from hcsflow.criteria.rules import Criterion
from hcsflow.settings import SchemaSettings


@dataclass(frozen=True)
class Estimate:
    """What one run needs, from the method's measured rates (BENCHMARKS.md).

    ``seconds``: the expected wall time on ``threads`` threads or processes (``gpus`` GPUs),
    without margin; ``mem_mb`` its peak memory; ``disk_mb`` what it leaves on disk (run file,
    final state), ``work_mb`` what it needs besides while it runs (checkpoints, a solver's case);
    ``note`` how it was estimated. :attr:`runtime` is what the scheduler is asked for (with a
    margin).
    """

    seconds: float
    mem_mb: int
    threads: int = 1
    gpus: int = 0
    disk_mb: float = 1.0
    work_mb: float = 0.0
    note: str = ""
    #: the scheduler's runtime is margin x seconds + 10 minutes
    margin: float = 3.0

    @property
    def core_seconds(self) -> float:
        """CPU time: ``seconds x threads`` (for a GPU run, the host thread)."""
        return self.seconds * (1 if self.gpus else self.threads)

    @property
    def gpu_seconds(self) -> float:
        return self.seconds * self.gpus

    @property
    def runtime(self) -> int:
        """Minutes to ask the scheduler for: ``10 + margin x seconds / 60``, rounded up."""
        return int(math.ceil(10.0 + self.margin * self.seconds / 60.0))


@runtime_checkable
class Backend(Protocol):
    """One simulation method of the gas-solid HCS.

    Attributes
    ----------
    name
        The method's name in configs, paths and run files (``cfd_dem``); the command line
        spells it with ``-`` (``cfd-dem``).
    title
        One line for help texts.
    settings_type
        Its numerical settings: a frozen dataclass built from the schema section ``name``
        (:func:`hcsflow.settings.settings_type`).
    criterion
        How its runs are judged (:mod:`hcsflow.criteria.rules`): the paper's rule for it, the
        error-bar convention, the run variables it needs.
    paper_setup
        How the paper ran the method, in words (what a reduced study is compared with).
    """

    name: str
    title: str
    settings_type: type[SchemaSettings]
    criterion: Criterion
    #: the paper's runs of this method (replicates, t_end, grid), for the figure captions
    paper_setup: str
    #: what its final state holds: "particles" or "field" (:mod:`hcsflow.snapshot`)
    state_kind: str

    def resolution(self, settings: SchemaSettings) -> str:
        """The grid or resolution of ``settings`` in words (e.g. ``8 nodes per d``)."""

    def check(self, case: RunCase, settings: SchemaSettings) -> None:
        """Refuse, before any job, a case these settings cannot run (ConfigError, naming the
        setting and what is allowed); the schema's ranges are already checked."""

    def estimate(self, case: RunCase, settings: SchemaSettings) -> Estimate:
        """The resources one run of ``case`` needs (for Snakemake's ``resources:``)."""

    def run(self, case: RunCase, settings: SchemaSettings, initial: str | os.PathLike[str] | None,
            out: str | os.PathLike[str], *, threads: int = 1, **options: Any) -> None:
        """Run ``case`` from the shared initial state ``initial`` (None: generate it from the
        case's seed and replicate) and write the run file ``out`` (:mod:`hcsflow.output`)
        atomically, after the run's last state (:mod:`hcsflow.snapshot`, at
        ``final_state_path(out)``); ``threads`` processes or threads; ``options`` the method's
        own run options (:meth:`add_run_options`). Resumes from a checkpoint of an interrupted
        run. Raises :class:`SolverFailed` when the solver fails (its log kept), ValueError for
        bad input."""

    def add_run_options(self, parser: argparse.ArgumentParser) -> None:
        """Add the method's own options to ``hcsflow run <method>`` (beside the case, its
        settings, ``--initial``, ``--out`` and ``--threads``, which every method has)."""

    def register_cli(self, validate: Any, bench: Any) -> None:
        """Add the method's ``hcsflow validate ...`` and ``hcsflow bench ...`` commands."""


class SolverFailed(RuntimeError):
    """A solver run failed; the message says where its log was kept."""


def run_options(args: argparse.Namespace, names: Mapping[str, str]) -> dict[str, Any]:
    """The method's own options from parsed arguments: ``{option: args.<dest>}``."""
    return {option: getattr(args, dest) for option, dest in names.items()}
