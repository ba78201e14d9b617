"""Figures of the study, drawn with matplotlib (Agg backend, no display needed); one module per
figure kind:

- :mod:`.hcst`: the HCSt temperature ``T/T0`` from the closed form (``hcst_dataset``,
  ``plot_hcst``);
- :mod:`.critical_size`: the paper's Fig. 1 (``fig1_critical_size_phi``, ``L*_c`` against phi)
  and Fig. 2 (``fig2_critical_size_re``, ``L*_c`` against ``Re_T0``) from the critical-size
  tables;
- :mod:`.critical_size_time`: ``L*_c`` against the observation time ``t*`` under the fraction
  rule and the method's own rule (``critical_size_time_figure``);
- :mod:`.onset_times`: the paper's Fig. 3 (``fig3_onset_times``, ``t*_vv`` and ``t*_c`` against
  ``L*``) from the stability tables;
- :mod:`.stability`: the linear-theory ``L*_c`` (vortex, clustering) against phi at ``t* = 0``
  and a decision time, with simulated ``L*_c`` overlaid (``linear_stability_figure``);
- :mod:`.diagnostics`: the time series of every size of one condition (its ``diagnostics``,
  imported from the module: a lazy name equal to a module's would be hidden by it);
- :mod:`.snapshot`: the 3D picture of a final state (``snapshot_picture``, pyvista off-screen)
  and its VTK file for ParaView;
- :mod:`.cli`: ``register_cli``, the ``hcsflow figure`` subcommands.

The names are imported on first use, so that ``import hcsflow.figures.cli`` (done by every
``hcsflow`` command) does not load matplotlib.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS: dict[str, str] = {
    "hcst_dataset": "hcst",
    "plot_hcst": "hcst",
    "FigureResult": "_common",
    "fig1_critical_size_phi": "critical_size",
    "fig2_critical_size_re": "critical_size",
    "critical_size_rows": "critical_size",
    "critical_size_time_figure": "critical_size_time",
    "fig3_onset_times": "onset_times",
    "linear_stability_figure": "stability",
    "diagnostics_dataset": "diagnostics",
    "local_solids_fraction": "snapshot",
    "snapshot_picture": "snapshot",
    "render_backend": "snapshot",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])
