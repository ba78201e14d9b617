"""The physical case of one run, shared by the backends.

Nondimensional in the particle diameter ``d``, the particle density ``rho_s`` and the initial
granular temperature ``T0``. The ranges are the config schema's (``$defs`` of
``workflow/schemas/config.schema.yaml``), checked through :func:`hcsflow.config.check_value`, so
that a backend refuses the same values with the same words as the config and the command line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hcsflow.schema import CASE_ARGUMENTS, ConfigError, check_value


@dataclass(frozen=True)
class RunCase:
    """One (case, replicate) of a study.

    ``phi`` mean solids fraction, ``restitution`` normal restitution ``e``, ``re_t0`` initial
    thermal Reynolds number ``rho_f d sqrt(T0)/mu_f``, ``box_length`` ``L/d``, ``t_end`` final
    ``t* = t sqrt(T0)/d``, ``rho_star`` ``rho_s/rho_f``; ``seed``/``replicate`` identify the
    shared initial particle state (:mod:`hcsflow.initial`). The physical values are stored as
    ``float``. A bad value raises :class:`hcsflow.config.ConfigError` (a ValueError) naming the
    field and its range.
    """

    phi: float
    restitution: float
    re_t0: float
    box_length: float
    t_end: float
    rho_star: float = 1000.0
    seed: int = 0
    replicate: int = 0

    def __post_init__(self) -> None:
        for name in CASE_ARGUMENTS:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
                raise ConfigError(f"{name} = {value!r} must be a real number")
            if not math.isfinite(float(value)):
                raise ConfigError(f"{name} = {value!r} must be finite")
            check_value(name, float(value), name)
            object.__setattr__(self, name, float(value))
        for name in ("seed", "replicate"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
                raise ConfigError(f"{name} = {value!r} is out of range: must be an integer >= 0")
