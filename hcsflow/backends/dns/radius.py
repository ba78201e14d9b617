"""The input radius of the spheres that gives them the hydrodynamic radius ``d/2``.

Link bounce-back puts the no-slip surface of a sphere of input radius ``a`` (the radius of its
solid map, :mod:`.solid_map`) near, not at, ``a``: the sphere acts as one of hydrodynamic radius
``a_h`` (Ladd 1994, J. Fluid Mech. 271, 311). :func:`hydrodynamic_radius` measures ``a_h`` as
:mod:`.validate` does: the steady Stokes drag on the sphere fixed in a dilute periodic cell of
``L = 3 d`` nodes (solids fraction ~0.02), solved for the radius at which Hasimoto's (1959)
series gives that drag, averaged over :data:`N_POSITIONS` sub-grid positions of the centre.
At 10 nodes per ``d`` an input radius of ``d/2`` gives ``a_h = 1.0064 d/2`` (1.009 at the one
position of the drag validation), so a run placed with ``a = d/2`` at nominal ``phi`` is
hydrodynamically at 1.019 ``phi``; at 4 nodes per ``d``, ``a_h = 0.986 d/2``.

:func:`calibrate_input_radius` finds the input radius whose ``a_h`` is ``d/2`` (fixed-point
iteration on the nearly constant offset ``a_h - a``), and :func:`run_radii` gives the radii of
a run under the two settings of ``dns.radius_calibration``:

* ``hydrodynamic`` (the default): input radius from the calibration, hydrodynamic radius
  ``d/2`` (to the tolerance of the calibration);
* ``input``: input radius ``d/2`` (the behaviour before December 2026), hydrodynamic radius
  measured.

In both, collisions and lubrication act at the surface of radius ``d/2``, and mass and moment
of inertia are those of a sphere of diameter ``d``.

The calibration runs on the CPU in float64 at ``nu = 1/6`` (``tau_+ = 1``) and the default magic
parameter 3/16, with the sphere at the fixed sub-grid positions :data:`POSITIONS`: a
deterministic function of the resolution. With TRT at
magic 3/16 the wall location of link bounce-back does not depend on the viscosity (exact for
plane walls), so one viscosity serves every run. The results for the resolutions in
the table module :data:`TABLE_PATH` are committed (:func:`write_table` rewrites it; a test
recomputes one entry). A run at a resolution without an entry stops with an error that says
how to add one (a calibration costs about ``(resolution/10)^5`` x 8 min on one core: at 16
nodes per d, over an hour), rather than calibrate at the start of every run.
"""

from __future__ import annotations

import importlib
import math
import pprint
from functools import lru_cache
from pathlib import Path
from typing import Any

from scipy.optimize import brentq

from hcsflow.backends.dns import lattice
from hcsflow.backends.dns.stokes import CALIBRATION_BOX, fixed_sphere_drag, hasimoto_k

MODES = ("hydrodynamic", "input")
"""Allowed values of ``dns.radius_calibration``."""
CALIBRATION_NU = 1.0 / 6.0
"""Lattice viscosity of the calibration (``tau_+ = 1``)."""
CALIBRATION_TOL = 1e-3
"""Relative tolerance on ``a_h = d/2`` at which :func:`calibrate_input_radius` stops."""
TABLE_PATH = Path(__file__).with_name("radius_table.py")
"""Committed calibrations (a Python module, so that it is packaged with the code):
``TABLE[str(resolution)]`` -> the record of :func:`calibrate_input_radius` (radii in ``d``)."""


def _r3_offsets(count: int) -> tuple[tuple[float, float, float], ...]:
    """``count`` sub-grid centre offsets in [-1/2, 1/2)^3: the additive recurrence of Roberts'
    R3 sequence (``frac(1/2 + k alpha)``, ``alpha = (1/g, 1/g^2, 1/g^3)``, ``g^4 = g + 1``),
    minus 1/2; deterministic and evenly spread."""
    g = 1.2207440846057596
    alpha = (1.0 / g, 1.0 / g**2, 1.0 / g**3)
    return tuple(tuple(float((0.5 + k * a) % 1.0) - 0.5 for a in alpha)
                 for k in range(1, count + 1))


N_POSITIONS = 8
"""Sub-grid positions of the sphere over which :func:`mean_hydrodynamic_radius` averages."""
POSITIONS = _r3_offsets(N_POSITIONS)
"""Centre offsets from the cell centre (lattice units) of the calibration runs."""


@lru_cache(maxsize=256)
def hydrodynamic_radius(resolution: int, input_radius: float,
                        offset: tuple[float, float, float] = (0.25, 0.25, 0.25), *,
                        nu: float = CALIBRATION_NU, magic: float = lattice.DEFAULT_MAGIC,
                        dtype: str = "float64", device: str = "cpu", tol: float = 1e-5,
                        max_steps: int = 40000, boundary: str = "bounce_back") -> dict[str, Any]:
    """Hydrodynamic radius ``a_h`` (lattice units) of a sphere of ``input_radius`` (lattice
    units) centred at ``offset`` from the cell centre.

    Solves ``F/(6 pi mu a_h U) = K_Hasimoto(4 pi a_h^3/(3 L^3))`` for ``a_h`` in the cell of
    ``L = round(3 resolution)`` nodes. Returns ``{"a_h", "a_input", "n", "run"}`` (``run`` the
    raw drag run of :func:`.stokes.fixed_sphere_drag`; ``boundary`` as there). Memoised: do
    not change the result.
    """
    radius = float(input_radius)
    n = int(round(CALIBRATION_BOX * int(resolution)))
    if not 0.25 * resolution <= radius <= 0.75 * resolution:
        raise ValueError(f"input_radius = {input_radius!r} must be within [d/4, 3d/4] of "
                         f"resolution d = {resolution}")
    run = fixed_sphere_drag(n, radius, nu, magic, dtype, device, tol, max_steps,
                             offset=tuple(offset), boundary=boundary)
    ratio = run["force"] / (6.0 * math.pi * run["mu"] * run["superficial_velocity"])

    def mismatch(a_h: float) -> float:
        return ratio / a_h - hasimoto_k(4.0 * math.pi * a_h**3 / (3.0 * n**3))

    a_h = brentq(mismatch, 0.7 * radius, 1.3 * radius, xtol=1e-12)
    return {"a_h": a_h, "a_input": radius, "n": n, "run": run}


def mean_hydrodynamic_radius(resolution: int, input_radius: float) -> float:
    """Mean of :func:`hydrodynamic_radius` over the :data:`POSITIONS` (lattice units).

    At one position the solid map, and so ``a_h``, changes in steps as the input radius grows
    (at 8 nodes per d by 2.7% from one step to the next); a moving sphere samples every
    sub-grid position, and the mean over several is a much finer function of the radius.
    """
    return float(sum(hydrodynamic_radius(int(resolution), float(input_radius), off)["a_h"]
                     for off in POSITIONS) / len(POSITIONS))


def calibrate_input_radius(resolution: int, *, rel_tol: float = CALIBRATION_TOL,
                           max_iter: int = 6) -> dict[str, Any]:
    """The input radius whose mean hydrodynamic radius is ``d/2`` at ``resolution`` nodes per d.

    From ``a = d/2``, steps ``a <- a + (d/2 - a_h(a))`` until the target is bracketed, then
    regula falsi within the bracket (``a_h`` grows with ``a``); stops at
    ``|a_h/(d/2) - 1| <= rel_tol`` or after ``max_iter`` evaluations (each
    :data:`N_POSITIONS` drag runs), keeping the closest. Returns, in units of ``d``:
    ``input_radius``, ``hydrodynamic_radius``, ``hydrodynamic_radius_at_half_d`` (``a_h`` of
    an input radius ``d/2``) and ``iterations`` ``[[a, a_h], ...]``.
    """
    d = _resolution(resolution)
    target = 0.5 * d
    a = target
    history: list[tuple[float, float]] = []
    lo: tuple[float, float] | None = None
    hi: tuple[float, float] | None = None
    for _ in range(int(max_iter)):
        a_h = mean_hydrodynamic_radius(d, a)
        history.append((a, a_h))
        if abs(a_h / target - 1.0) <= rel_tol:
            break
        if a_h < target:
            lo = (a, a_h) if lo is None or a > lo[0] else lo
        else:
            hi = (a, a_h) if hi is None or a < hi[0] else hi
        if lo is not None and hi is not None:
            a = lo[0] + (target - lo[1]) * (hi[0] - lo[0]) / (hi[1] - lo[1])
        else:
            a = a + (target - a_h)
    best = min(history, key=lambda pair: abs(pair[1] - target))
    return {"resolution": d, "input_radius": best[0] / d, "hydrodynamic_radius": best[1] / d,
            "hydrodynamic_radius_at_half_d": history[0][1] / d,
            "iterations": [[a_ / d, h / d] for a_, h in history],
            "positions": N_POSITIONS, "nu": CALIBRATION_NU, "magic": lattice.DEFAULT_MAGIC,
            "rel_tol": rel_tol}


@lru_cache(maxsize=64)
def psm_input_radius(resolution: int, nu: float, magic: float = lattice.DEFAULT_MAGIC, *,
                     rel_tol: float = CALIBRATION_TOL, max_iter: int = 5) -> dict[str, Any]:
    """The input radius whose hydrodynamic radius is ``d/2`` with the partially saturated
    method (:mod:`.psm`) at the lattice viscosity ``nu`` of a run.

    The PSM's no-slip surface moves with ``tau_+`` (measured at 10 nodes per d: the drag of an
    input radius ``d/2`` 1-2% from Zick & Homsy at ``tau_+ = 1``, 14-18% above at 0.68), so the
    calibration is made at the run's own ``nu``: :func:`hydrodynamic_radius` of the PSM sphere
    in the dilute cell at one sub-grid position (the solid fraction is a smooth function of the
    position, unlike the staircase of bounce-back), iterated ``a <- a + (d/2 - a_h(a))`` to
    ``|a_h/(d/2) - 1| <= rel_tol``. Returns, in ``d``: ``input_radius``,
    ``hydrodynamic_radius``, ``hydrodynamic_radius_at_half_d`` and ``iterations``, with ``nu``
    and ``tau_plus``. Memoised per process (a calibration is a few dilute-cell drag runs: about
    a minute at 8 nodes per d on two cores).
    """
    d = _resolution(resolution)
    target = 0.5 * d
    a = target
    history: list[tuple[float, float]] = []
    for _ in range(int(max_iter)):
        a_h = hydrodynamic_radius(d, a, nu=float(nu), magic=float(magic),
                                  boundary="psm")["a_h"]
        history.append((a, a_h))
        if abs(a_h / target - 1.0) <= rel_tol:
            break
        a = a + (target - a_h)
    best = min(history, key=lambda pair: abs(pair[1] - target))
    return {"resolution": d, "input_radius": best[0] / d, "hydrodynamic_radius": best[1] / d,
            "hydrodynamic_radius_at_half_d": history[0][1] / d,
            "iterations": [[a_ / d, h / d] for a_, h in history], "nu": float(nu),
            "tau_plus": lattice.tau_from_viscosity(float(nu)), "rel_tol": rel_tol}


def _resolution(resolution: Any) -> int:
    if not isinstance(resolution, int) or isinstance(resolution, bool) or not (
            4 <= resolution <= 64):
        try:
            ok = int(resolution) == resolution and 4 <= int(resolution) <= 64
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise ValueError(f"dns.resolution = {resolution!r} must be an integer in [4, 64]")
    return int(resolution)


@lru_cache(maxsize=1)
def _table() -> dict[str, Any]:
    from hcsflow.backends.dns import radius_table

    return dict(importlib.reload(radius_table).TABLE)


@lru_cache(maxsize=64)
def calibration(resolution: int, compute: bool = False) -> dict[str, Any]:
    """The calibration at ``resolution``: the committed entry of :data:`TABLE_PATH`; without
    one, :func:`calibrate_input_radius` if ``compute`` (memoised), else ValueError saying how
    to add it. Radii in ``d``; ``source`` says which."""
    d = _resolution(resolution)
    entry = _table().get(str(d))
    if entry is not None:
        return {**entry, "source": f"table {TABLE_PATH.name}"}
    if not compute:
        have = sorted(int(k) for k in _table())
        raise ValueError(
            f"dns.resolution = {d} has no committed radius calibration (resolutions {have}); "
            "set dns.radius_calibration: input, or add it with python -c 'from "
            f"hcsflow.backends.dns.radius import write_table; write_table([{d}])' (about "
            f"{30.0 * (d / 10.0) ** 5 * 2 * N_POSITIONS / 60.0:.0f} min on one core)")
    return {**calibrate_input_radius(d), "source": "computed"}


def run_radii(resolution: int, mode: str = "hydrodynamic",
              compute: bool = False) -> dict[str, Any]:
    """Radii of a run, in ``d``: ``input_radius`` (the solid map's), ``hydrodynamic_radius``
    (from the calibration), ``contact_radius`` (collisions and lubrication: 1/2) and
    ``radius_calibration`` (``mode``, one of :data:`MODES`). A resolution without a committed
    calibration is a ValueError unless ``compute`` (:func:`calibration`), except with ``input``,
    whose hydrodynamic radius is then NaN (not measured)."""
    if mode not in MODES:
        raise ValueError(f"dns.radius_calibration = {mode!r} must be one of {list(MODES)}")
    if mode == "input" and not compute and str(_resolution(resolution)) not in _table():
        # nothing to look up: the input radius is d/2, its hydrodynamic radius not measured
        return {"input_radius": 0.5, "hydrodynamic_radius": math.nan, "contact_radius": 0.5,
                "radius_calibration": mode, "radius_calibration_source": "none"}
    cal = calibration(resolution, compute)
    if mode == "hydrodynamic":
        a_in, a_h = cal["input_radius"], cal["hydrodynamic_radius"]
    else:
        a_in, a_h = 0.5, cal["hydrodynamic_radius_at_half_d"]
    return {"input_radius": float(a_in), "hydrodynamic_radius": float(a_h),
            "contact_radius": 0.5, "radius_calibration": mode,
            "radius_calibration_source": cal["source"]}


def write_table(resolutions: list[int], path: Path = TABLE_PATH) -> dict[str, Any]:
    """Compute :func:`calibrate_input_radius` at ``resolutions`` and write the table module
    ``path`` (merged with the entries already in :data:`TABLE_PATH`); returns the table."""
    entries = dict(_table()) if TABLE_PATH.exists() else {}
    for d in resolutions:
        entries[str(int(d))] = calibrate_input_radius(int(d))
    entries = dict(sorted(entries.items(), key=lambda kv: int(kv[0])))
    path.write_text(
        '"""Input radius of a sphere whose hydrodynamic radius is d/2, per resolution (nodes '
        'per d).\n\nWritten by :func:`hcsflow.backends.dns.radius.write_table` (CPU, float64, '
        'nu 1/6,\nmagic 3/16, dilute cell of 3 d, 8 sub-grid positions); radii in d. Do not '
        'edit.\n"""\n\nTABLE = ' + pprint.pformat(entries, width=96, sort_dicts=False) + "\n")
    _table.cache_clear()
    calibration.cache_clear()
    return entries
