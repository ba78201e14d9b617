"""What decides a size: one criterion object per method, held by its backend.

A criterion says what makes one series (a replicate, or the replicate mean) unstable, which
time rules apply to it, the paper's time and replicate rule for its method, the error-bar
convention of ``L*_c`` and the run variables it needs. The assessment
(:mod:`hcsflow.criteria.verdicts`) asks the runs' backend for its criterion and has no branch on
the method.

- :class:`RatioCriterion` (particle methods, paper: DNS and CFD-DEM): the clustering ratio
  ``R1/R2`` of the mass spectrum reaches the threshold (by or at ``t_end``).
- :class:`DphiCriterion` (grid methods, paper: KT-TFM): ``dphi_max = (max phi - min phi)/phi``
  exceeds ``dphi_threshold`` at ``t_end`` and is rising there (least-squares slope over
  ``slope_window`` > 0, our reading of "increasing").
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from hcsflow.criteria.critical_size import CONVENTIONS
from hcsflow.criteria.options import TIME_RULES, CriteriaOptions
from hcsflow.criteria.series import Series, dphi_criterion_over_time
from hcsflow.spectra import variant_definition


class Criterion(Protocol):
    """The interface :mod:`hcsflow.criteria.verdicts` uses (see the module doc)."""

    paper_rules: Mapping[str, str]
    time_rules: tuple[str, ...]
    time_rule_note: str
    error_convention: str
    required_variables: tuple[str, ...]
    needs_slope: bool
    onset_note: str
    #: the key of :meth:`hcsflow.criteria.series.Series.evaluate` that holds a series' onset of
    #: this criterion (``t_c``, ``t_dphi``): the event the fraction rule counts
    onset_key: str
    #: the onset in words, for tables and captions
    onset_text: str
    #: where a run's growth-rate window lies (:mod:`hcsflow.criteria.growth`): after ``t_vv``
    #: or ending at ``t_end``
    growth_anchor: str
    #: a linear theory's rate ``d ln R1/dt*`` for a run: ``(run attributes, t*) -> rate``, or None
    theory_rate: Callable[[Mapping[str, Any], float], float] | None

    def unstable(self, values: Mapping[str, Any], opt: CriteriaOptions) -> bool:
        """Whether one series' values (:meth:`hcsflow.criteria.series.Series.evaluate`) are
        unstable by this criterion under ``opt``."""

    def unstable_over_time(self, series: Series, at: np.ndarray, opt: CriteriaOptions
                           ) -> np.ndarray:
        """The verdict on one series at every time of ``at`` (``t*``), each exactly what
        :meth:`unstable` reads with ``t_end`` at that time (bool array like ``at``)."""

    def describe(self, opt: CriteriaOptions) -> str:
        """The rule in words (recorded in every table)."""


def _onset_text(opt: CriteriaOptions) -> str:
    m, p = opt.mass_variable, opt.momentum_variable
    return (
        f"onset times: first rise of {p}1/{p}2 (t_vv) and {m}1/{m}2 (t_c) to "
        f"{opt.ratio_threshold:g}"
        + (", a ratio at or above it at the first output counted at that time"
           if opt.count_initial else ", never at the first output")
    )


def _fraction_text(opt: CriteriaOptions) -> str:
    return f"the Kaplan-Meier fraction F >= {opt.fraction_threshold:g}"


def _fraction_convention(opt: CriteriaOptions) -> str:
    return (f"L_c where F crosses {opt.fraction_threshold:g}, linear in L* between the bracketing "
            f"sizes, {opt.confidence:.0%} percentile bootstrap interval over replicates "
            f"({opt.bootstrap_samples} resamples, seed {opt.bootstrap_seed})")


@dataclass(frozen=True)
class RatioCriterion:
    """Unstable when ``R1/R2`` reaches ``ratio_threshold``: at or before ``t_end``
    (``by_t_end``, the onset time ``t_c <= t_end``) or at ``t_end`` (``at_t_end``)."""

    paper_rules: Mapping[str, str]
    error_convention: str
    onset_note: str = "onset times from the particle spectra"
    time_rules: tuple[str, ...] = TIME_RULES
    time_rule_note: str = ""
    required_variables: tuple[str, ...] = ()
    needs_slope: bool = False
    onset_key: str = "t_c"
    onset_text: str = "t*_c, the first rise of R1/R2 to the threshold"
    growth_anchor: str = "t_vv"
    theory_rate: Callable[[Mapping[str, Any], float], float] | None = None

    def __post_init__(self) -> None:
        _check(self)

    def unstable(self, values: Mapping[str, Any], opt: CriteriaOptions) -> bool:
        if opt.time_rule == "at_t_end":
            return bool(values["R1R2_t_end"] >= opt.ratio_threshold)
        return bool(values["t_c"] <= opt.t_end)

    def unstable_over_time(self, series: Series, at: np.ndarray, opt: CriteriaOptions
                           ) -> np.ndarray:
        at = np.asarray(at, dtype=float)
        ratio = series.ratios()["c"]
        if opt.time_rule == "at_t_end":
            with np.errstate(invalid="ignore"):
                return np.interp(at, series.t, ratio) >= opt.ratio_threshold
        t_c = series.evaluate(opt, strict_slope=False)["t_c"]
        return np.isfinite(t_c) & (t_c <= at)

    def describe(self, opt: CriteriaOptions) -> str:
        m, thr, t_end = opt.mass_variable, opt.ratio_threshold, opt.t_end
        if opt.replicate_rule == "fraction":
            rule = (f"unstable if {_fraction_text(opt)} of the replicates' R1/R2 ({m}, "
                    f"{variant_definition(opt.spectrum)}) reach {thr:g} at or before "
                    f"t* = {t_end:g}")
            return f"{rule}; {_fraction_convention(opt)}; {_onset_text(opt)}"
        who = ("the replicate mean mean(R1)/mean(R2)" if opt.replicate_rule == "mean"
               else "any replicate's R1/R2")
        when = (f"reaches {thr:g} at or before t* = {t_end:g}" if opt.time_rule == "by_t_end"
                else f"is at least {thr:g} at t* = {t_end:g}")
        rule = f"unstable if {who} ({m}, {variant_definition(opt.spectrum)}) {when}"
        return f"{rule}; {CONVENTIONS[self.error_convention]}; {_onset_text(opt)}"


@dataclass(frozen=True)
class DphiCriterion:
    """Unstable when ``dphi_max(t_end) > dphi_threshold`` and its least-squares slope over the
    output points in ``[t_end - slope_window, t_end]`` is positive."""

    paper_rules: Mapping[str, str] = field(
        default_factory=lambda: {"time_rule": "at_t_end", "replicate_rule": "mean"})
    error_convention: str = "bounds"
    onset_note: str = (
        "onset times from the field spectra are information only, not the criterion "
        "(dphi_max): the initial field is the particle state Gaussian-filtered onto the grid, "
        "which suppresses the higher modes, so R1/R2 and P1/P2 start far above 1 and give no "
        "onset time until they have fallen below 1 and risen again"
    )
    time_rules: tuple[str, ...] = ("at_t_end",)
    time_rule_note: str = (
        "its criterion (dphi_max above dphi_threshold and rising) is evaluated at t_end"
    )
    required_variables: tuple[str, ...] = ("dphi_max",)
    needs_slope: bool = True
    onset_key: str = "t_dphi"
    onset_text: str = ("t*_dphi, the first output at which dphi_max exceeds its threshold and "
                       "rises over the slope window")
    growth_anchor: str = "t_end"
    theory_rate: Callable[[Mapping[str, Any], float], float] | None = None

    def __post_init__(self) -> None:
        _check(self)

    def unstable(self, values: Mapping[str, Any], opt: CriteriaOptions) -> bool:
        return bool(
            values["dphi_max_at_t_end"] > opt.dphi_threshold and values["dphi_max_slope"] > 0.0
        )

    def unstable_over_time(self, series: Series, at: np.ndarray, opt: CriteriaOptions
                           ) -> np.ndarray:
        if series.dphi is None:
            raise ValueError("the dphi_max criterion needs dphi_max in every run")
        return dphi_criterion_over_time(series.t, series.dphi, at, opt.dphi_threshold,
                                        opt.slope_window)

    def describe(self, opt: CriteriaOptions) -> str:
        t_end = opt.t_end
        if opt.replicate_rule == "fraction":
            rule = (f"unstable if {_fraction_text(opt)} of the replicates have met the dphi_max "
                    f"criterion (dphi_max > {opt.dphi_threshold:g} and rising over "
                    f"{opt.slope_window:g} t*) at some output up to t* = {t_end:g}")
            return f"{rule}; {_fraction_convention(opt)}; {_onset_text(opt)}"
        who = "the replicate-mean" if opt.replicate_rule == "mean" else "any replicate's"
        rule = (
            f"unstable if {who} dphi_max at t* = {t_end:g} exceeds {opt.dphi_threshold:g} "
            f"and its least-squares slope over the output points in "
            f"[{t_end - opt.slope_window:g}, {t_end:g}] is > 0"
        )
        return f"{rule}; {CONVENTIONS[self.error_convention]}; {_onset_text(opt)}"


def _check(criterion: Any) -> None:
    if criterion.error_convention not in CONVENTIONS:
        raise ValueError(f"error_convention = {criterion.error_convention!r} is not one of "
                         f"{list(CONVENTIONS)}")
    if set(criterion.paper_rules) != {"time_rule", "replicate_rule"}:
        raise ValueError("paper_rules must give time_rule and replicate_rule")
    if criterion.paper_rules["time_rule"] not in criterion.time_rules:
        raise ValueError(f"paper time_rule {criterion.paper_rules['time_rule']!r} is not among "
                         f"{list(criterion.time_rules)}")
