"""Numerical settings of the KT-TFM and their checks.

:data:`TfmSettings` holds what a run needs besides its case (:class:`hcsflow.case.RunCase`): one
field per key of the config schema's ``tfm`` section, with its default and range (lengths in
units of the particle diameter ``d``, times in ``t* = t sqrt(T0)/d``; the SI values
``diameter`` (m), ``gas_density`` (kg/m^3) and ``gas_viscosity`` (Pa s) only fix the unit system
of the OpenFOAM case, :func:`hcsflow.backends.tfm.closures.solver_units`; the kinetic-theory
sub-models are v1912's names, and why the defaults are closest to GTSH is in
:mod:`hcsflow.backends.tfm.closures`). A value out of range raises
:class:`hcsflow.config.ConfigError` (a ValueError) naming ``tfm.<key>`` and the range; beyond
the schema, ``time_step <= output_interval``.

The grid has ``n = L/h`` cells per side (:func:`n_cells_per_side`; ``h = cell_size`` must
divide ``L = box_length``). The initial state is one of :data:`INITIAL_KINDS` or an
initial-state file. :class:`TfmError` is what a failed or diverged OpenFOAM run raises.
"""

from __future__ import annotations

from hcsflow.schema import ConfigError
from hcsflow.settings import SchemaSettings, settings_type

INITIAL_KINDS = ("particles", "uniform")


class TfmError(RuntimeError):
    """The OpenFOAM run failed or diverged; the message says how and where the log is."""


class _TfmChecks(SchemaSettings):
    def check(self) -> None:
        if self.time_step > self.output_interval:  # type: ignore[attr-defined]
            raise ConfigError(
                f"tfm.time_step = {self.time_step!r} is out of range: must be <= "  # type: ignore[attr-defined]
                f"output_interval = {self.output_interval!r}"  # type: ignore[attr-defined]
            )


#: Numerical settings of a KT-TFM run: one field per key of the config schema's ``tfm`` section.
TfmSettings = settings_type(
    "tfm", "TfmSettings",
    "Numerical settings of a KT-TFM run (the config's ``tfm`` section; each key's meaning, range "
    "and default are in the config schema). Lengths in d, times in t*.", base=_TfmChecks)


def n_cells_per_side(box_length: float, cell_size: float) -> int:
    """Cells per side ``n = L/h``; ``cell_size`` must divide ``box_length`` (to 1e-9)."""
    ratio = float(box_length) / float(cell_size)
    n = int(round(ratio))
    if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
        raise ValueError(
            f"cell_size = {cell_size!r} does not divide box_length = {box_length!r} "
            f"(L/h = {ratio:.6g}); choose a cell size that gives an integer number of cells"
        )
    return n
