"""The options of the criteria: spectrum variant, momentum part, time and replicate rules.

Every option has the paper's value as default; ``time_rule`` and ``replicate_rule`` default to
the paper's rule of each method (its backend's criterion, :mod:`hcsflow.criteria.rules`). The
config's ``criteria:`` section and ``hcsflow criteria`` set them; every table records them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields, replace
from typing import Any, Protocol

import numpy as np

from hcsflow.spectra import VARIANTS, spectrum_name, variant_definition

#: Momentum spectra the vortex criterion may use: option value -> quantity.
MOMENTUM_PARTS: dict[str, str] = {"total": "P", "longitudinal": "P_long", "transverse": "P_trans"}
#: ``by_t_end``: reached at or before t_end (the paper's verdict); ``at_t_end``: at t_end.
TIME_RULES: tuple[str, ...] = ("by_t_end", "at_t_end")
#: ``any``: one replicate suffices; ``mean``: the replicate-mean spectra (or dphi_max) decide;
#: ``fraction``: the fraction of replicates clustered by ``t_end`` (Kaplan-Meier, of the onset
#: times) reaches ``fraction_threshold`` (:mod:`hcsflow.criteria.survival`).
REPLICATE_RULES: tuple[str, ...] = ("any", "mean", "fraction")


class MethodRules(Protocol):
    """What :meth:`CriteriaOptions.for_method` reads of a method's criterion."""

    paper_rules: Mapping[str, str]
    time_rules: tuple[str, ...]
    time_rule_note: str


@dataclass(frozen=True)
class CriteriaOptions:
    """How the criteria are applied (module doc); ``None`` rules take the method's paper rule."""

    t_end: float = 200.0
    spectrum: str = "sum"
    momentum: str = "total"
    ratio_threshold: float = 1.0
    time_rule: str | None = None
    replicate_rule: str | None = None
    dphi_threshold: float = 0.01
    slope_window: float = 10.0
    count_initial: bool = False
    fraction_threshold: float = 0.5
    confidence: float = 0.9
    bootstrap_samples: int = 1000
    bootstrap_seed: int = 0
    growth_window: float = 50.0

    def __post_init__(self) -> None:
        for name, allow_zero in (("t_end", False), ("ratio_threshold", False),
                                 ("dphi_threshold", True), ("slope_window", False),
                                 ("growth_window", False)):
            object.__setattr__(self, name, _check_positive(name, getattr(self, name),
                                                           allow_zero=allow_zero))
        for name, closed in (("fraction_threshold", True), ("confidence", False)):
            value = _check_positive(name, getattr(self, name))
            if value > 1.0 or (value == 1.0 and not closed):
                bound = "(0, 1]" if closed else "(0, 1)"
                raise ValueError(f"{name} = {getattr(self, name)!r} must be a number in {bound}")
            object.__setattr__(self, name, value)
        for name, low in (("bootstrap_samples", 10), ("bootstrap_seed", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
                raise ValueError(f"{name} = {value!r} must be an integer >= {low}")
            object.__setattr__(self, name, int(value))
        choices = {
            "spectrum": tuple(VARIANTS),
            "momentum": tuple(MOMENTUM_PARTS),
            "time_rule": (None, *TIME_RULES),
            "replicate_rule": (None, *REPLICATE_RULES),
        }
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                shown = [a for a in allowed if a is not None]
                raise ValueError(f"{name} = {getattr(self, name)!r} is not one of {shown}")
        if not isinstance(self.count_initial, bool | np.bool_):
            raise ValueError(f"count_initial = {self.count_initial!r} must be true or false")

    def for_method(self, method: str, criterion: MethodRules) -> CriteriaOptions:
        """These options with the method's paper rules (``criterion``: its backend's criterion,
        :mod:`hcsflow.criteria.rules`) filled in where they are ``None``; ValueError if a rule
        does not apply to the method."""
        rules = {k: getattr(self, k) or v for k, v in criterion.paper_rules.items()}
        if rules["time_rule"] not in criterion.time_rules:
            raise ValueError(
                f"time_rule = {rules['time_rule']!r} does not apply to method {method!r}: "
                f"{criterion.time_rule_note}; use one of {list(criterion.time_rules)} or leave "
                "it unset"
            )
        if rules["replicate_rule"] == "fraction" and rules["time_rule"] != (
                criterion.paper_rules["time_rule"]):
            raise ValueError(
                f"time_rule = {rules['time_rule']!r} does not go with replicate_rule = "
                "'fraction': the fraction rule counts the replicates whose onset is at or "
                f"before t_end; leave time_rule unset for method {method!r}"
            )
        return replace(self, **rules)

    @property
    def mass_variable(self) -> str:
        return spectrum_name("R", self.spectrum)

    @property
    def momentum_variable(self) -> str:
        return spectrum_name(MOMENTUM_PARTS[self.momentum], self.spectrum)


def _check_positive(name: str, value: Any, *, allow_zero: bool = False) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        x = math.nan
    ok = np.isfinite(x) and (x >= 0.0 if allow_zero else x > 0.0)
    if not ok or isinstance(value, bool):
        bound = "[0, inf)" if allow_zero else "(0, inf)"
        raise ValueError(f"{name} = {value!r} must be a finite number in {bound}")
    return x




#: The criterion's settings as recorded in every table (columns) and result (attributes).
OPTION_COLUMNS: tuple[str, ...] = (
    *(f.name for f in fields(CriteriaOptions)),
    "mass_spectrum",
    "momentum_spectrum",
    "spectrum_definition",
)


def options_record(opt: CriteriaOptions) -> dict[str, Any]:
    """The options as table columns / attributes, with the spectrum's definition in words."""
    return {
        **asdict(opt),
        "mass_spectrum": opt.mass_variable,
        "momentum_spectrum": opt.momentum_variable,
        "spectrum_definition": variant_definition(opt.spectrum),
    }
