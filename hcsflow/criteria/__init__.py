"""Onset-of-clustering criteria of the paper, one per method, and the critical size ``L*_c``.

Modules: :mod:`.options` (spectrum variant, rules, thresholds), :mod:`.series` (onset times and
ratios of one series), :mod:`.rules` (the criterion objects the backends hold),
:mod:`.critical_size` (``L*_c`` and its error bar), :mod:`.survival` (onset-time
distributions: the Kaplan-Meier fraction clustered, the fraction rule and its bootstrap
interval), :mod:`.growth` (growth rates of ``R1`` and ``P1``), :mod:`.verdicts`
(:func:`assess`, the verdicts), :mod:`.time_dependence` (``L*_c(t*)``, the onset tables)
and :mod:`.tables` (the files).

Input: the run files (:mod:`hcsflow.output`) of one condition ``(method, phi, restitution, re_t0,
rho_star)``, every box size ``L* = box_length`` and its replicates. Output: per size, stable or
unstable by the method's rule, the onset times, the ratios at the first output and at ``t_end``,
and ``L*_c`` with the error bar the paper defines for that method.

The paper's rules (Setup), the defaults
---------------------------------------
DNS
    A size is unstable if ANY replicate reaches ``R1/R2 >= 1`` at or before ``t* = t_end`` (200).
    ``L*_c`` is the smallest unstable size; the error bar is symmetric, ``+/- (L*_c - L*_s)`` with
    ``L*_s`` the largest stable size below it.
CFD-DEM
    The replicate-mean ratio ``mean(R1)/mean(R2)`` is formed at every output time (replicates are
    linearly interpolated onto a common ``t*`` grid when their output times differ); a size is
    unstable if that ratio reaches 1 at or before ``t_end``. ``L*_c = (L*_s + L*_u)/2`` with
    ``L*_s`` the largest stable and ``L*_u`` the smallest unstable size, which are the bounds.
KT-TFM
    ``dphi_max = (max phi_ijk - min phi_ijk)/phi`` (from the run file). A size is unstable if
    ``dphi_max(t_end) > 0.01`` and ``dphi_max`` is increasing at ``t_end``. "Increasing" is our
    reading: the least-squares slope of ``dphi_max`` over the output points with
    ``t_end - slope_window <= t* <= t_end`` is positive (``slope_window`` a parameter, default 10).
    With several replicates the criterion is applied to the replicate-mean ``dphi_max`` (our choice;
    the paper does not say). ``L*_c`` as for CFD-DEM.

Options (:class:`CriteriaOptions`; ``hcsflow criteria`` and the config's ``criteria:`` section)
-----------------------------------------------------------------------------------------------
``spectrum``
    The spectrum variant (:data:`hcsflow.spectra.VARIANTS`): ``sum`` (default: shell sums over
    ``round(|n|) = m``), ``average``, ``floor`` or ``axis``; every run file holds all of them, so
    the criteria can be re-evaluated without rerunning.
``momentum``
    ``total`` (``P``, default), ``longitudinal`` (``P_long``) or ``transverse`` (``P_trans``): the
    momentum spectrum of ``P1/P2`` and ``t_vv``.
``time_rule``
    ``by_t_end``: the ratio reaches the threshold at or before ``t_end`` (the paper's verdict, DNS
    and CFD-DEM default); ``at_t_end``: the ratio is at or above the threshold at ``t_end`` (the
    paper's error-bar paragraph). The TFM's ``dphi_max`` criterion is evaluated at ``t_end`` only.
``replicate_rule``
    ``any``: a size is unstable if any replicate alone is (DNS default); ``mean``: the rule is
    applied to the replicate-mean spectra (or ``dphi_max``) (CFD-DEM and TFM default);
    ``fraction``: the Kaplan-Meier fraction of replicates whose onset (``t_c``; TFM ``t_dphi``)
    is at or before ``t_end`` reaches ``fraction_threshold`` (0.5); ``L*_c`` is where it
    crosses, linear in ``L*``, with a percentile bootstrap interval over replicates at
    ``confidence`` (0.9; ``bootstrap_samples`` 1000, ``bootstrap_seed`` 0).
``growth_window``
    Width in ``t*`` (50) of the growth-rate fits of ``R1`` and ``P1`` (:mod:`.growth`).
``ratio_threshold``, ``dphi_threshold``, ``slope_window``
    1, 0.01 and 10 (t*).
``count_initial``
    Off by default. On, a ratio already at or above the threshold at the first output counts as
    an onset at that time: the rule before December 2026, kept only to reproduce older tables.

Onset times (paper, Fig. 3): ``t*_vv`` the first time ``P1/P2`` rises to the threshold, ``t*_c``
the first time ``R1/R2`` does (and ``t*_c23`` for ``R2/R3``, which the paper monitors), each by
linear interpolation between the two output points that bracket the first upward crossing, over
the whole series (so onset times after ``t_end`` are reported, but do not make a size unstable).
The initial state is never an onset: a ratio at or above the threshold at the first output gives
no onset time until it has fallen below and risen again (flag ``starts_above``); NaN with flag
``never`` if it is never reached. Replicate rule ``any``: per size the earliest over replicates;
``mean``: from the replicate-mean spectra. Every method also gets the per-replicate values.
"""

from __future__ import annotations

import importlib
from typing import Any

# A name that is also a module of this package is bound here, so that importing the module
# (which sets the package's attribute to it) cannot hide the function. A lazily exported name
# must not be a module's name: importing that module first would bind the package's attribute
# to the module and the function would never be looked up (why assess lives in .verdicts).
from hcsflow.criteria.critical_size import CONVENTIONS as CONVENTIONS
from hcsflow.criteria.critical_size import STATUSES as STATUSES
from hcsflow.criteria.critical_size import critical_size as critical_size

#: Name -> the module (of this package) that defines it. Imported on first use, so that the
#: lower modules (:mod:`.options`, :mod:`.series`, :mod:`.rules`, which the backends' protocol
#: uses) load without the upper ones (:mod:`.verdicts` and what follows it read the backend
#: registry): no import cycle through this package.
_EXPORTS: dict[str, str] = {
    "CriterionResult": "verdicts",
    "assess": "verdicts",
    "assess_many": "verdicts",
    "assess_tables": "verdicts",
    "MOMENTUM_PARTS": "options",
    "OPTION_COLUMNS": "options",
    "REPLICATE_RULES": "options",
    "TIME_RULES": "options",
    "CriteriaOptions": "options",
    "options_record": "options",
    "Criterion": "rules",
    "DphiCriterion": "rules",
    "RatioCriterion": "rules",
    "Onsets": "survival",
    "fraction_at": "survival",
    "kaplan_meier": "survival",
    "write_tables": "tables",
    "critical_size_time": "time_dependence",
    "critical_size_time_table": "time_dependence",
    "onset_tables": "time_dependence",
    "CONDITION_ATTRS": "series",
    "ONSET_FLAGS": "series",
    "Onset": "series",
    "condition_key": "series",
    "first_crossing": "series",
    "group_by_condition": "series",
    "max_until": "series",
    "onset": "series",
    "tail_slope": "series",
    "value_at": "series",
}

__all__ = sorted([*_EXPORTS, "CONVENTIONS", "STATUSES", "critical_size"])


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
