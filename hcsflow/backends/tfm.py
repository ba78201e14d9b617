"""KT-TFM backend: the gas-solid HCS as a two-fluid model with kinetic theory (OpenFOAM v1912).

A case is a cubic periodic box of side ``L = box_length d`` (cyclic on all six faces), split
into cubic cells of side ``cell_size d`` (1 d by default, the paper's grid), without gravity,
the gas at rest, solved by ``reactingTwoPhaseEulerFoam`` (the case is rendered from the jinja2
templates under ``templates/tfm/``). Units: OpenFOAM works in SI; the nondimensional case
(``d``, ``rho_s``, ``T0``) is mapped by :func:`hcsflow.theory.si_units` (air-like gas and
``d = 100 um`` by default: only ``rho* = rho_s/rho_f`` and ``Re_T0 = rho_f d sqrt(T0)/mu_f``
matter). Time ``t* = t sqrt(T0)/d``.

Closures (``constant/``)
------------------------
* Mean drag: ``Beetstra`` (v1912 codes ``K = 0.75 CdRe mu_f/d^2 phi`` with
  ``CdRe = 24 (1-phi) [F0 + F1(Re)]``, i.e. ``K = 18 mu_f phi (1-phi) F(phi, Re)/d^2``, the
  same ``beta`` as :func:`hcsflow.theory.beetstra_beta`); ``swarmCorrection none``.
* Kinetic theory with the Theta equation solved (``equilibrium off``), radial distribution
  ``CarnahanStarling`` (``g0 = 1/(1-phi) + 3 phi/(2(1-phi)^2) + phi^2/(2(1-phi)^3)``, identical
  to ``chi = (1 - phi/2)/(1 - phi)^3``), friction off (``alphaMinFriction = alphaMax``, which no
  state reaches).
* Closest to GTSH (Garzo, Tenneti, Subramaniam & Hrenya 2012), among what v1912 offers:
  granular pressure ``Lun``: ``p_s = rho_s phi Theta [1 + 2 (1+e) phi g0]``, exactly the GTSH/
  Enskog equation of state (``SyamlalRogersOBrien`` drops the kinetic part ``rho_s phi
  Theta``). Viscosity ``Syamlal``: its kinetic part carries the inelastic factor
  ``[1 + (2/5)(1+e)(3e-1) phi g0]/(3-e)`` of the Garzo-Dufty (1999) Enskog solution on which
  GTSH builds (``Gidaspow`` and ``HrenyaSinclair`` use the elastic dilute value with a
  ``1/((1+e) g0)`` factor, the latter with a riser mean-free-path limiter). Conductivity
  ``Syamlal``: the inelastic ``eta = (1+e)/2``, ``(41 - 33 eta)`` form of the same family.
  Not expressible in v1912 and so absent: the GTSH gas-phase corrections of the transport
  coefficients, the density-gradient (Dufour-like) heat flux ``-mu grad(phi)``, the
  ``(1 + 3 a2/16)`` Sonine factor of the cooling rate and the ``zeta`` of the Navier-Stokes
  coefficients of a driven, inelastic gas; so the TFM onset of clustering is expected to
  differ from GTSH linear stability (the paper's KT-TFM used MFiX's GTSH implementation).

GTSH thermal drag (``system/fvOptions``)
----------------------------------------
OpenFOAM's Theta equation in a uniform state reads (measured on v1912, see the project notes)
``1.5 phi rho_s dTheta/dt = -gamma_c Theta - 3 beta Theta + Sp Theta`` with ``gamma_c`` the
collisional dissipation (Haff's rate without the ``(1 + 3 a2/16)`` factor) and ``beta`` the mean
drag coefficient; GTSH damps with ``2 gamma/m = 36 mu_f R_diss/(rho_s d^2)``,
``R_diss = R0 + K Re_T``. With a ``scalarSemiImplicitSource`` of constant ``Sp`` on
``Theta.particles``, ``Sp = 3 beta - 1.5 phi rho_s B'`` turns the drag damping into ``B'``.
``B'`` is piecewise constant in time (one source per segment with ``timeStart``/``duration``;
v1912 has no time-varying ``Sp``), :func:`thermal_drag_schedule`:

    B'(t*) [per t*] = 36 R0/(rho* Re_T0) + [36 K/rho* + A_c0 (3 a2/16)] <sqrt(y_HCSt)>_segment

where ``<sqrt(y_HCSt)>`` is the exact mean of ``sqrt(T/T0)`` of the GTSH HCSt closed form
(:func:`hcsflow.theory.temperature_ratio`) over the segment and ``A_c0 = (8/sqrt(pi)) phi chi
(1 - e^2)`` is OpenFOAM's collisional coefficient, so the second term also restores the Sonine
factor. What is left (documented limitation, measured by the tests): the ``sqrt(Theta)``
dependence enters on the *theory's* trajectory, not on the solved Theta (exact for the
uniform HCSt, open-loop otherwise); ``Sp`` is one number for every cell, computed at the mean
``phi`` and at zero slip (``F(phi, 0)``), so in a clustered state the correction is not local
(cells of other ``alpha`` keep ``3 beta(alpha) - 3 beta(phi)`` of the OpenFOAM drag sink, and
the Reynolds-number part of ``F`` remains); the slip production term ``J2`` of OpenFOAM is kept.
``thermal_drag="openfoam"`` switches the correction off (``3 beta Theta`` only).

Initial fields
--------------
From the shared particle state of the (case, replicate) (:mod:`hcsflow.initial`), filtered onto
the grid with the Gaussian of :func:`hcsflow.initial.filter_to_grid`: ``alpha.particles = phi_c``,
``U.particles = u_c`` and ``Theta.particles = (<|v|^2>_c - |u_c|^2)/3``, the temperature that
the resolved velocity does not carry (``<.>_c`` the same filter weights; non-negative by
Cauchy-Schwarz). ``initial="uniform"`` gives ``alpha = phi``, ``U = 0``, ``Theta = T0``: the
HCSt verification case. The gas starts at rest.

Diagnostics
-----------
Read from the written time directories every ``output_interval`` in ``t*``: ``dphi_max =
(max alpha - min alpha)/phi``, the solids-mass-weighted mean ``Theta``, the resolved
fluctuation energy ``T_resolved = sum(alpha |U - U_mean|^2)/(3 sum alpha)``, the total solids
volume, and the field spectra (:func:`hcsflow.spectra.field_spectra_dataset`). In the run file
(:mod:`hcsflow.output`) ``T_ratio = <Theta>/Theta0`` (``Theta0`` its initial value, without the
resolved energy: attribute ``T_ratio_includes_resolved = 0``) and ``T_total_ratio =
(<Theta> + T_resolved)/T0`` is recorded beside it.

Runs
----
:func:`run_tfm` renders the case (or resumes it from its latest complete time when the case
directory exists with the same parameters), runs ``blockMesh``, ``decomposePar`` and
``mpirun --allow-run-as-root -np N reactingTwoPhaseEulerFoam -parallel`` when ``n_procs > 1``
(``reconstructPar`` afterwards), prints progress lines, stops and reports on a non-zero exit
code (a NaN is trapped as SIGFPE), a NaN in the log or in a field, a negative Theta or an
alpha outside ``(0, alphaMax)``, keeps the solver log on failure and writes the run file
atomically.

Two measured v1912 behaviours shape the case. (1) The filtered particle state is not
divergence-free for the mixture (gas at rest, solids moving); the first step projects it, and
the non-conservative ``alpha div(phi)`` term of the alpha equation changed the solids volume
by 3.3e-6 in that one step at ``dt* = 0.02``. The run therefore starts with a step of
``1e-4 time_step`` that grows by 1.2 per step (about 50 extra steps); the solids volume is then
conserved to about 1e-9. (2) Across ``processorCyclic`` patches (a periodic face pair split
between ranks) v1912 does not conserve the solids (1.8e-3 relative by ``t* = 1`` with two z
slabs), across plain processor patches it does; the case is decomposed with the ``manual``
method into z slabs shifted by half a slab (:func:`cell_decomposition`), which keeps every
periodic pair inside one rank. Two ranks then match serial to 1e-11.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hcsflow.case import RunCase

TEMPLATE_DIR = Path(__file__).resolve().parents[2] / "templates" / "tfm"
"""Directory of the jinja2 case templates."""

SOLVER = "reactingTwoPhaseEulerFoam"
FOAM_VERSION = "v1912"
PRESSURE = 1.0e5
"""Reference pressure of the (incompressible) case, Pa; it does not enter the dynamics."""
GAS_TEMPERATURE = 300.0
"""Uniform thermodynamic temperature of both phases, K (no heat transfer takes place)."""

VISCOSITY_MODELS = ("Syamlal", "Gidaspow", "HrenyaSinclair")
CONDUCTIVITY_MODELS = ("Syamlal", "Gidaspow", "HrenyaSinclair")
GRANULAR_PRESSURE_MODELS = ("Lun", "SyamlalRogersOBrien")
RADIAL_MODELS = ("CarnahanStarling", "LunSavage", "SinclairJackson")
THERMAL_DRAG_MODES = ("gtsh", "openfoam")
INITIAL_KINDS = ("particles", "uniform")

#: Fields of a time directory that the diagnostics read.
DIAGNOSTIC_FIELDS = ("alpha.particles", "U.particles", "Theta.particles")
#: Fields every complete time directory holds (checked before a resume).
RESTART_FIELDS = (
    "alpha.particles", "alpha.air", "U.particles", "U.air", "Theta.particles",
    "T.particles", "T.air", "p", "p_rgh",
)

_FINGERPRINT = "hcsflow_case.json"
_SOLVER_LOG = f"log.{SOLVER}"


STARTUP_STEP_FRACTION = 1.0e-4
"""First time step as a fraction of ``time_step`` (see :func:`write_case`)."""

GAS_CONSTANT = 8314.47
"""Universal gas constant as OpenFOAM uses it, J/(kmol K)."""


def gas_molar_mass(gas_density: float) -> float:
    """Molar mass (kg/kmol) that gives ``gas_density`` at :data:`PRESSURE` and
    :data:`GAS_TEMPERATURE` for a perfect gas: ``M = rho R T/p``."""
    return gas_density * GAS_CONSTANT * GAS_TEMPERATURE / PRESSURE


class TfmError(RuntimeError):
    """The OpenFOAM run failed or diverged; the message says how and where the log is."""


# --------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class TfmSettings:
    """Numerical settings of the KT-TFM (lengths in ``d``, times in ``t*``).

    ``cell_size`` grid spacing (must divide ``box_length``); ``filter_fwhm`` width of the
    Gaussian filter of the initial particle state; ``diameter``/``gas_density``/
    ``gas_viscosity`` the SI values of ``d``, ``rho_f``, ``mu_f``; ``output_interval`` the
    diagnostics interval; ``time_step`` the largest step (the solver may lower it to keep the
    Courant number below ``max_courant``); ``thermal_drag`` ``"gtsh"`` (corrected, see the
    module doc) or ``"openfoam"``; ``schedule_tolerance`` the largest relative change of
    ``sqrt(y_HCSt)`` within one segment of the correction; ``n_modes`` spectral modes;
    ``k_form``/``eps_m`` the thermal-drag closure of :mod:`hcsflow.theory`; the kinetic-theory
    model names; ``n_outer_correctors``/``n_correctors``/``n_alpha_subcycles`` of PIMPLE.
    """

    cell_size: float = 1.0
    filter_fwhm: float = 4.0
    diameter: float = 1.0e-4
    gas_density: float = 1.2
    gas_viscosity: float = 1.8e-5
    output_interval: float = 0.5
    time_step: float = 0.02
    max_courant: float = 0.3
    thermal_drag: str = "gtsh"
    schedule_tolerance: float = 0.01
    n_modes: int = 3
    k_form: str = "mfix_exa"
    eps_m: float = 0.01
    viscosity_model: str = "Syamlal"
    conductivity_model: str = "Syamlal"
    granular_pressure_model: str = "Lun"
    radial_model: str = "CarnahanStarling"
    alpha_max: float = 0.63
    residual_alpha: float = 1.0e-6
    n_outer_correctors: int = 1
    n_correctors: int = 2
    n_alpha_subcycles: int = 1

    def __post_init__(self) -> None:
        for name in ("cell_size", "filter_fwhm", "diameter", "gas_density", "gas_viscosity",
                     "output_interval", "time_step"):
            _check_range(name, getattr(self, name), 0.0, math.inf, low_open=True)
        _check_range("max_courant", self.max_courant, 0.0, 1.0, low_open=True)
        _check_range("schedule_tolerance", self.schedule_tolerance, 0.0, 0.5, low_open=True)
        _check_range("eps_m", self.eps_m, 0.0, 1.0, low_open=True, high_open=True)
        _check_range("alpha_max", self.alpha_max, 0.5, 0.74)
        _check_range("residual_alpha", self.residual_alpha, 0.0, 1e-3, low_open=True)
        _check_choice("thermal_drag", self.thermal_drag, THERMAL_DRAG_MODES)
        _check_choice("k_form", self.k_form, ("mfix_exa", "mfix"))
        _check_choice("viscosity_model", self.viscosity_model, VISCOSITY_MODELS)
        _check_choice("conductivity_model", self.conductivity_model, CONDUCTIVITY_MODELS)
        _check_choice("granular_pressure_model", self.granular_pressure_model,
                      GRANULAR_PRESSURE_MODELS)
        _check_choice("radial_model", self.radial_model, RADIAL_MODELS)
        for name, low in (("n_modes", 2), ("n_outer_correctors", 1), ("n_correctors", 1),
                          ("n_alpha_subcycles", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
                raise ValueError(f"{name} = {value!r} is out of range: must be an integer >= {low}")
        if self.time_step > self.output_interval:
            raise ValueError(
                f"time_step = {self.time_step!r} is out of range: must be <= output_interval = "
                f"{self.output_interval!r}"
            )


def _check_range(name: str, value: Any, low: float, high: float, *, low_open: bool = False,
                 high_open: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} = {value!r} must be a real number")
    v = float(value)
    ok = math.isfinite(v) or (high == math.inf and v == math.inf and not high_open)
    ok = ok and (v > low if low_open else v >= low) and (v < high if high_open else v <= high)
    if not ok or not math.isfinite(v):
        left = "(" if low_open else "["
        right = ")" if high_open or high == math.inf else "]"
        raise ValueError(f"{name} = {value!r} is out of range: must be in {left}{low:g}, "
                         f"{high:g}{right}")
    return v


def _check_choice(name: str, value: Any, allowed: Sequence[str]) -> None:
    if value not in allowed:
        raise ValueError(f"{name} = {value!r} is not allowed: must be one of {list(allowed)}")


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


# --------------------------------------------------------------------------- thermal drag


@dataclass(frozen=True)
class ScheduleSegment:
    """One piece of the correction: damping rate ``rate`` (per ``t*``) on ``[t_start, t_stop)``
    and the ``Sp`` (SI, ``kg m^-3 s^-1``) that gives it."""

    t_start: float
    t_stop: float
    rate: float
    sp: float


def openfoam_collision_coefficient(phi: float, restitution: float) -> float:
    """OpenFOAM's collisional cooling ``A_c0 = (8/sqrt(pi)) phi g0 (1 - e^2)`` (no Sonine
    factor): ``dy/dt* = -A_c0 y^(3/2)`` from ``gammaCoeff = 12 (1-e^2) phi^2 rho_s g0
    sqrt(Theta)/(d sqrt(pi))``."""
    from hcsflow import theory

    return float(8.0 / math.sqrt(math.pi) * phi * theory.chi(phi) * (1.0 - restitution**2))


def openfoam_drag_rate(phi: float, re_t0: float, rho_star: float) -> float:
    """OpenFOAM's drag damping of Theta per ``t*``: ``3 beta/(1.5 phi rho_s)`` at zero slip,
    ``= 36 (1-phi) F(phi, 0)/(rho* Re_T0)`` (per unit ``t*``)."""
    from hcsflow import theory

    return float(36.0 * (1.0 - phi) * theory.beetstra_drag(phi, 0.0) / (rho_star * re_t0))


def thermal_drag_schedule(case: RunCase, settings: TfmSettings) -> list[ScheduleSegment]:
    """Piecewise-constant GTSH damping rate ``B'(t*)`` and its ``Sp`` (see the module doc).

    Segment ends are placed where ``sqrt(y_HCSt)`` has changed by ``schedule_tolerance``
    (relative) since the segment start; each segment's rate uses the exact segment mean of
    ``sqrt(y_HCSt)``: with ``u = y^-1/2``, ``du/dt* = (A + B u)/2``, so
    ``int sqrt(y) dt* = int 2 du/(u (A + B u)) = (2/A) [ln(u/(A + B u))]_{u(t0)}^{u(t1)}``.
    The last segment runs to ``t_end``.
    """
    from hcsflow import theory

    coef = theory.hcst_coefficients(case.phi, case.restitution, case.re_t0, case.rho_star,
                                    settings.k_form, settings.eps_m)  # type: ignore[arg-type]
    k = float(theory.k_coefficient(case.phi, settings.k_form))  # type: ignore[arg-type]
    a_c0 = openfoam_collision_coefficient(case.phi, case.restitution)
    sonine = 3.0 * float(theory.a2(case.restitution)) / 16.0
    inertial = 36.0 * k / case.rho_star + a_c0 * sonine
    ab = coef.A / coef.B

    def u_of(t: float) -> float:
        return 1.0 + (1.0 + ab) * math.expm1(0.5 * coef.B * t)

    def t_of_u(u: float) -> float:
        return 2.0 / coef.B * math.log1p((u - 1.0) / (1.0 + ab))

    units = solver_units(case, settings)
    beta = 3.0 * beta_si(case, settings)
    mass = 1.5 * case.phi * units.density
    segments: list[ScheduleSegment] = []
    t0 = 0.0
    while t0 < case.t_end:
        u0 = u_of(t0)
        t1 = min(case.t_end, t_of_u(u0 * (1.0 + settings.schedule_tolerance)))
        if case.t_end - t1 < 1e-9 * case.t_end:
            t1 = case.t_end
        u1 = u_of(t1)
        mean_sqrt_y = (2.0 / coef.A) * math.log(u1 * (coef.A + coef.B * u0)
                                                / (u0 * (coef.A + coef.B * u1))) / (t1 - t0)
        rate = coef.B + inertial * mean_sqrt_y
        sp = beta - mass * rate / units.time
        segments.append(ScheduleSegment(t0, t1, rate, sp))
        t0 = t1
    return segments


# --------------------------------------------------------------------------- units


def solver_units(case: RunCase, settings: TfmSettings):  # -> theory.SolverUnits
    """The SI unit system of the case (:func:`hcsflow.theory.si_units`)."""
    from hcsflow import theory

    return theory.si_units(case.re_t0, case.rho_star, settings.diameter, settings.gas_density,
                           settings.gas_viscosity)


def beta_si(case: RunCase, settings: TfmSettings) -> float:
    """OpenFOAM's Beetstra ``K`` at ``phi`` and zero slip, ``kg m^-3 s^-1``:
    ``18 mu_f phi (1-phi) F(phi, 0)/d^2``."""
    from hcsflow import theory

    return float(theory.beetstra_beta(case.phi, 0.0, settings.gas_viscosity, settings.diameter))


# --------------------------------------------------------------------------- initial fields


@dataclass
class InitialFields:
    """Nondimensional initial fields on the grid, indexed ``[i, j, k]`` = (x, y, z) cell:
    ``alpha`` (n, n, n), ``velocity`` (3, n, n, n) in ``sqrt(T0)``, ``theta`` (n, n, n) in
    ``T0``; ``kind`` says where they came from."""

    alpha: NDArray[np.float64]
    velocity: NDArray[np.float64]
    theta: NDArray[np.float64]
    kind: str
    attrs: dict[str, Any] = field(default_factory=dict)


def uniform_fields(phi: float, n_cells: int) -> InitialFields:
    """``alpha = phi``, ``U = 0``, ``Theta = T0 = 1``: the HCSt verification state."""
    shape = (n_cells, n_cells, n_cells)
    return InitialFields(np.full(shape, float(phi)), np.zeros((3, *shape)), np.ones(shape),
                         "uniform")


def fields_from_particles(positions: NDArray[np.float64], velocities: NDArray[np.float64],
                          box_length: float, n_cells: int, fwhm: float) -> InitialFields:
    """Filter a particle state (``d = 1``, ``T0 = 1`` units) onto the grid.

    ``alpha_c`` and ``u_c`` from :func:`hcsflow.initial.filter_to_grid`; the sub-grid
    temperature ``Theta_c = (<|v|^2>_c - |u_c|^2)/3`` with ``<|v|^2>_c`` the same filter applied
    to the squared velocity components, so that the solids mass-weighted sum of
    ``3 Theta_c/2 + |u_c|^2/2`` equals the particles' kinetic energy.
    """
    from hcsflow.initial import filter_to_grid

    pos = np.asarray(positions, dtype=np.float64)
    vel = np.asarray(velocities, dtype=np.float64)
    alpha, u = filter_to_grid(pos, vel, box_length, n_cells, fwhm)
    _, v2 = filter_to_grid(pos, vel**2, box_length, n_cells, fwhm)
    theta = (v2.sum(axis=0) - (u**2).sum(axis=0)) / 3.0
    theta = np.maximum(theta, 0.0)
    if not np.all(alpha > 0.0):
        raise ValueError(
            f"the filtered solids fraction has {int(np.sum(alpha <= 0))} empty cell(s); "
            f"use a wider filter (filter_fwhm = {fwhm}) or coarser cells"
        )
    return InitialFields(alpha, u, theta, "particles",
                         {"n_particles": int(pos.shape[0]), "filter_fwhm": float(fwhm)})


def mean_theta(alpha: NDArray[np.float64], theta: NDArray[np.float64]) -> float:
    """Solids mass-weighted mean ``sum(alpha Theta)/sum(alpha)`` (equal cell volumes)."""
    return float(np.sum(alpha * theta) / np.sum(alpha))


def resolved_temperature(alpha: NDArray[np.float64], velocity: NDArray[np.float64]) -> float:
    """Resolved fluctuation energy ``sum(alpha |U - U_m|^2)/(3 sum(alpha))``, ``U_m`` the
    solids mass-weighted mean velocity (units of ``T0`` when ``U`` is in ``sqrt(T0)``)."""
    w = alpha / np.sum(alpha)
    mean_u = np.tensordot(velocity, w, axes=3)
    dev = velocity - mean_u[:, None, None, None]
    return float(np.sum(w * np.sum(dev**2, axis=0)) / 3.0)


# --------------------------------------------------------------------------- OpenFOAM files


def format_scalar_field(values: NDArray[np.float64] | float, precision: int = 12) -> str:
    """``internalField`` text: ``uniform x`` or ``nonuniform List<scalar> N (...)`` in the
    one-block ``blockMesh`` order (cell ``i + N j + N^2 k`` for array element ``[i, j, k]``)."""
    if np.ndim(values) == 0:
        return f"uniform {float(values):.{precision}g}"
    flat = np.asarray(values, dtype=np.float64).ravel(order="F")
    body = "\n".join(f"{x:.{precision}g}" for x in flat)
    return f"nonuniform List<scalar> \n{flat.size}\n(\n{body}\n)"


def format_vector_field(values: NDArray[np.float64] | Sequence[float], precision: int = 12) -> str:
    """``internalField`` text of a vector field given as (3,) (uniform) or (3, n, n, n)."""
    arr = np.asarray(values, dtype=np.float64)
    if arr.ndim == 1:
        return "uniform (" + " ".join(f"{x:.{precision}g}" for x in arr) + ")"
    flat = np.stack([arr[c].ravel(order="F") for c in range(3)], axis=1)
    body = "\n".join(f"({a:.{precision}g} {b:.{precision}g} {c:.{precision}g})"
                     for a, b, c in flat)
    return f"nonuniform List<vector> \n{flat.shape[0]}\n(\n{body}\n)"


_INTERNAL = re.compile(rb"internalField\s+(uniform|nonuniform)\s*")


def read_internal_field(path: str | os.PathLike[str], n_cells: int | None = None
                        ) -> NDArray[np.float64]:
    """The ``internalField`` of an ASCII OpenFOAM field file, as a flat array.

    Scalars give shape ``(n,)``, vectors ``(n, 3)``, in OpenFOAM's cell order; a ``uniform``
    value is broadcast to ``n_cells`` entries (required then). Raises ``ValueError`` naming the
    file when it is truncated or not ASCII.
    """
    data = Path(path).read_bytes()
    m = _INTERNAL.search(data)
    if m is None:
        raise ValueError(f"{path}: no internalField entry (not an ASCII OpenFOAM field?)")
    rest = data[m.end():]
    if m.group(1) == b"uniform":
        end = rest.index(b";")
        text = rest[:end].replace(b"(", b" ").replace(b")", b" ")
        value = np.array(text.split(), dtype=np.float64)
        if n_cells is None:
            raise ValueError(f"{path}: uniform field needs n_cells to be broadcast")
        if value.size == 1:
            return np.full(n_cells, value[0])
        return np.tile(value, (n_cells, 1))
    mm = re.match(rb"List<(scalar|vector)>\s*(\d+)\s*\(", rest)
    if mm is None:
        raise ValueError(f"{path}: cannot parse the nonuniform internalField header")
    kind, count = mm.group(1), int(mm.group(2))
    body_start = mm.end()
    if kind == b"scalar":
        end = rest.index(b")", body_start)
        values = np.array(rest[body_start:end].split(), dtype=np.float64)
        if values.size != count:
            raise ValueError(f"{path}: expected {count} values, read {values.size} (truncated?)")
        return values
    end = rest.index(b")\n)", body_start) + 1 if b")\n)" in rest else rest.rindex(b")")
    text = rest[body_start:end].replace(b"(", b" ").replace(b")", b" ")
    values = np.array(text.split(), dtype=np.float64)
    if values.size != 3 * count:
        raise ValueError(f"{path}: expected {count} vectors, read {values.size / 3:g} (truncated?)")
    return values.reshape(count, 3)


def to_grid(flat: NDArray[np.float64], n_cells: int) -> NDArray[np.float64]:
    """OpenFOAM cell order back to ``[i, j, k]`` (scalars) or ``[c, i, j, k]`` (vectors)."""
    if flat.ndim == 1:
        return flat.reshape((n_cells,) * 3, order="F")
    return np.stack([flat[:, c].reshape((n_cells,) * 3, order="F") for c in range(3)])


# --------------------------------------------------------------------------- case writing


def _environment() -> Any:
    import jinja2

    return jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)),
                              undefined=jinja2.StrictUndefined, keep_trailing_newline=True,
                              autoescape=False)


def cell_decomposition(n_cells: int, n_procs: int) -> NDArray[np.int64]:
    """Rank of every cell (OpenFOAM cell order) for ``decomposePar``'s ``manual`` method.

    Slabs of ``n_cells/n_procs`` z layers, shifted by half a slab: rank
    ``floor(((k + s) mod n) n_procs/n)``, ``s = floor(n/(2 n_procs))``, so the layers ``k = 0``
    and ``k = n-1`` share a rank and the periodic faces stay inside it (no processorCyclic
    patch; see ``templates/tfm/system/decomposeParDict.j2``). Needs ``n >= 2 n_procs``.
    """
    if n_cells < 2 * n_procs:
        raise ValueError(f"n_procs = {n_procs} is out of range for {n_cells} cells per side: "
                         f"must be <= {n_cells // 2} (two z layers per rank)")
    shift = n_cells // (2 * n_procs)
    k = np.arange(n_cells)
    rank_of_layer = ((k + shift) % n_cells) * n_procs // n_cells
    return np.repeat(rank_of_layer, n_cells * n_cells).astype(np.int64)


def case_fingerprint(case: RunCase, settings: TfmSettings, initial: str) -> dict[str, Any]:
    """What must match for a case directory to be resumed."""
    return {"case": asdict(case), "settings": asdict(settings), "initial": initial,
            "solver": SOLVER, "foam_version": FOAM_VERSION}


def write_case(case_dir: str | os.PathLike[str], case: RunCase, settings: TfmSettings,
               fields: InitialFields, n_procs: int = 1) -> Path:
    """Render the OpenFOAM case from the templates into ``case_dir`` (created; must be empty).

    Writes ``system/``, ``constant/`` and ``0/`` (all fields the solver reads; the initial
    fields in SI units: ``Theta`` in ``m^2/s^2`` = ``T0 Theta*``, ``U`` in ``m/s``).
    """
    root = Path(case_dir)
    if root.exists() and any(root.iterdir()):
        raise ValueError(f"case_dir = {str(root)!r} exists and is not empty")
    n = n_cells_per_side(case.box_length, settings.cell_size)
    if n < 2 * settings.n_modes + 1:
        raise ValueError(
            f"n_modes = {settings.n_modes} needs at least {2 * settings.n_modes + 1} cells per "
            f"side, got {n} (box_length = {case.box_length}, cell_size = {settings.cell_size})"
        )
    if fields.alpha.shape != (n, n, n):
        raise ValueError(f"initial fields have shape {fields.alpha.shape}, the grid is {n}^3")
    units = solver_units(case, settings)
    env = _environment()
    schedule = thermal_drag_schedule(case, settings) if settings.thermal_drag == "gtsh" else []
    context: dict[str, Any] = {
        "box_length": case.box_length,
        "box_length_si": f"{case.box_length * units.length:.12g}",
        "n_cells": n,
        "t_unit": f"{units.time:.12g}",
        "t_end": case.t_end,
        "end_time": f"{case.t_end * units.time:.12g}",
        "delta_t": f"{settings.time_step * units.time:.12g}",
        # the first step projects the mixture flux onto div(phi) = 0 (the filtered state is
        # not divergence-free); its non-conservative alpha div(phi) term scales with the step,
        # so the run starts with a tiny step and grows it (x1.2 per step, adjustTimeStep)
        "first_delta_t": f"{settings.time_step * STARTUP_STEP_FRACTION * units.time:.12g}",
        "write_interval": f"{settings.output_interval * units.time:.12g}",
        "write_precision": 12,
        "time_precision": 12,
        "adjust_time_step": True,
        "max_courant": settings.max_courant,
        "n_procs": n_procs,
        "n_alpha_subcycles": settings.n_alpha_subcycles,
        "n_outer_correctors": settings.n_outer_correctors,
        "n_correctors": settings.n_correctors,
        "p_tolerance": 1e-10,
        "p_ref": PRESSURE,
        "p_min": 0.1 * PRESSURE,
        "diameter": f"{units.length:.12g}",
        "alpha_max": settings.alpha_max,
        "residual_alpha": settings.residual_alpha,
        "residual_re": 1e-3,
        "solid_density": f"{units.density:.12g}",
        "gas_density": f"{units.gas_density:.12g}",
        "gas_temperature": GAS_TEMPERATURE,
        "gas_molar_mass": f"{gas_molar_mass(units.gas_density):.12g}",
        "gas_viscosity": f"{units.gas_viscosity:.12g}",
        "restitution": case.restitution,
        "viscosity_model": settings.viscosity_model,
        "conductivity_model": settings.conductivity_model,
        "granular_pressure_model": settings.granular_pressure_model,
        "radial_model": settings.radial_model,
        "sources": [
            {"time_start": f"{s.t_start * units.time:.15g}",
             # the last segment is open-ended so that a step past t_end stays corrected
             "duration": f"{(s.t_stop - s.t_start) * units.time:.15g}"
             if i < len(schedule) - 1 else f"{10.0 * case.t_end * units.time:.15g}",
             "sp": f"{s.sp:.15g}"}
            for i, s in enumerate(schedule)
        ],
    }
    for sub in ("system", "constant", "0"):
        (root / sub).mkdir(parents=True, exist_ok=True)
    for name in ("blockMeshDict", "controlDict", "decomposeParDict", "fvSchemes", "fvSolution",
                 "fvOptions"):
        (root / "system" / name).write_text(env.get_template(f"system/{name}.j2").render(context))
    if n_procs > 1:
        ranks = cell_decomposition(n, n_procs)
        (root / "constant").mkdir(parents=True, exist_ok=True)
        (root / "constant" / "cellDecomposition").write_text(
            "FoamFile\n{\n    version     2.0;\n    format      ascii;\n    class       "
            "labelList;\n    object      cellDecomposition;\n}\n"
            f"{ranks.size}\n(\n" + "\n".join(map(str, ranks.tolist())) + "\n)\n")
    for name in ("g", "phaseProperties", "thermophysicalProperties.particles",
                 "thermophysicalProperties.air", "turbulenceProperties.air",
                 "turbulenceProperties.particles"):
        (root / "constant" / name).write_text(
            env.get_template(f"constant/{name}.j2").render(context))
    theta0 = units.temperature
    vel = units.velocity
    alpha = np.clip(fields.alpha, 0.0, 1.0)
    scalar_dims = {
        "alpha.particles": ("[0 0 0 0 0 0 0]", format_scalar_field(alpha)),
        "alpha.air": ("[0 0 0 0 0 0 0]", format_scalar_field(1.0 - alpha)),
        "Theta.particles": ("[0 2 -2 0 0 0 0]", format_scalar_field(fields.theta * theta0)),
        "T.particles": ("[0 0 0 1 0 0 0]", format_scalar_field(GAS_TEMPERATURE)),
        "T.air": ("[0 0 0 1 0 0 0]", format_scalar_field(GAS_TEMPERATURE)),
        "p": ("[1 -1 -2 0 0 0 0]", format_scalar_field(PRESSURE)),
        "p_rgh": ("[1 -1 -2 0 0 0 0]", format_scalar_field(PRESSURE)),
        "nut.particles": ("[0 2 -1 0 0 0 0]", format_scalar_field(0.0)),
        "alphat.particles": ("[1 -1 -1 0 0 0 0]", format_scalar_field(0.0)),
    }
    template = env.get_template("0/field.j2")
    for name, (dims, internal) in scalar_dims.items():
        (root / "0" / name).write_text(template.render(
            foam_class="volScalarField", name=name, dimensions=dims, internal_field=internal))
    vectors = {
        "U.particles": format_vector_field(fields.velocity * vel),
        "U.air": format_vector_field([0.0, 0.0, 0.0]),
    }
    for name, internal in vectors.items():
        (root / "0" / name).write_text(template.render(
            foam_class="volVectorField", name=name, dimensions="[0 1 -1 0 0 0 0]",
            internal_field=internal))
    return root


# --------------------------------------------------------------------------- time directories


def _time_dirs(root: Path) -> list[tuple[float, Path]]:
    """Time directories under ``root`` (names that parse as numbers), sorted by time."""
    out = []
    if not root.is_dir():
        return out
    for p in root.iterdir():
        if not p.is_dir():
            continue
        try:
            t = float(p.name)
        except ValueError:
            continue
        if math.isfinite(t):
            out.append((t, p))
    return sorted(out)


def _complete(time_dir: Path, fields: Sequence[str] = RESTART_FIELDS) -> bool:
    """Every field of ``fields`` present and its internalField readable to the end."""
    for name in fields:
        path = time_dir / name
        if not path.is_file():
            return False
        tail = path.read_bytes()[-200:]
        if b"boundaryField" not in path.read_bytes() or not tail.rstrip().endswith(b"}"):
            return False
    return True


def _processor_dirs(root: Path) -> list[Path]:
    return sorted(p for p in root.glob("processor[0-9]*") if p.is_dir())


def prune_incomplete_times(case_dir: str | os.PathLike[str]) -> list[str]:
    """Remove time directories (beyond ``0``) that an interruption left half written.

    In a decomposed case the latest time must be complete in every ``processor*`` directory,
    otherwise it is removed from all of them. Returns the names removed.
    """
    root = Path(case_dir)
    removed: list[str] = []
    procs = _processor_dirs(root)
    bases = procs if procs else [root]
    while True:
        latest = [(_time_dirs(b) or [(0.0, b / "0")])[-1] for b in bases]
        times = {t for t, _ in latest}
        t_max = max(times)
        if t_max == 0.0:
            break
        ok = len(times) == 1 and all(_complete(p) for _, p in latest)
        if ok:
            break
        for b in bases:
            for t, p in _time_dirs(b):
                if t == t_max:
                    shutil.rmtree(p)
                    removed.append(str(p.relative_to(root)))
    return removed


def latest_time(case_dir: str | os.PathLike[str]) -> float:
    """The latest written time (s) of the case, from ``processor0`` when decomposed."""
    root = Path(case_dir)
    procs = _processor_dirs(root)
    dirs = _time_dirs(procs[0] if procs else root)
    return dirs[-1][0] if dirs else 0.0


# --------------------------------------------------------------------------- running


def foam_environment(cwd: str | os.PathLike[str] | None = None) -> dict[str, str]:
    """Process environment for OpenFOAM: ``WM_PROJECT_DIR`` set, FPE trapping on, ``PWD``
    the working directory ``cwd`` (OpenFOAM warns when they differ)."""
    env = dict(os.environ)
    if cwd is not None:
        env["PWD"] = str(Path(cwd).resolve())
    env.setdefault("WM_PROJECT_DIR", "/usr/share/openfoam")
    env["FOAM_SIGFPE"] = "1"
    env.setdefault("OMPI_MCA_btl_vader_single_copy_mechanism", "none")
    return env


def _run_utility(args: Sequence[str], case_dir: Path, log_name: str) -> None:
    log = case_dir / log_name
    with open(log, "w") as fh:
        proc = subprocess.run(list(args), cwd=case_dir, stdout=fh, stderr=subprocess.STDOUT,
                              env=foam_environment(case_dir))
    if proc.returncode != 0:
        tail = log.read_text(errors="replace")[-2000:]
        raise TfmError(f"{args[0]} failed with exit code {proc.returncode} in {case_dir}; "
                       f"log {log}:\n{tail}")


_TIME_LINE = re.compile(r"^Time = ([0-9eE.+-]+)\s*$", re.MULTILINE)
_NAN = re.compile(r"(?<![A-Za-z])(nan|-nan|inf)(?![A-Za-z])", re.IGNORECASE)


def solver_command(n_procs: int) -> list[str]:
    """The solver command line: serial, or ``mpirun --allow-run-as-root -np N ... -parallel``."""
    if n_procs > 1:
        # yield when idle: ranks spin-wait otherwise, which stalls on a shared machine
        return ["mpirun", "--allow-run-as-root", "--oversubscribe", "--mca",
                "mpi_yield_when_idle", "1", "-np", str(n_procs), SOLVER, "-parallel"]
    return [SOLVER]


def run_solver(case_dir: str | os.PathLike[str], n_procs: int, t_unit: float, t_end: float,
               progress: Callable[[str], None] | None = print,
               progress_interval: float = 10.0, poll: float = 0.5) -> None:
    """Run (or resume) the solver in ``case_dir`` until ``t_end`` (``t*``), watching its log.

    Prints ``progress`` lines (``t*`` reached, rate in ``t*`` per wall second, time left) at
    most every ``progress_interval`` seconds. Stops the solver and raises :class:`TfmError`
    on a non-zero exit code, or as soon as a NaN/inf appears in the log (then the exit code is
    whatever the killed solver returns). The log ``log.reactingTwoPhaseEulerFoam`` is
    appended to across resumes.
    """
    root = Path(case_dir)
    log = root / _SOLVER_LOG
    start_wall = time.monotonic()
    t_start = latest_time(root) / t_unit
    last_report = start_wall
    with open(log, "ab") as fh:
        fh.write(f"\n// hcsflow: solver started from t* = {t_start:.6g}\n".encode())
        fh.flush()
        offset = log.stat().st_size
        proc = subprocess.Popen(solver_command(n_procs), cwd=root, stdout=fh,
                                stderr=subprocess.STDOUT, env=foam_environment(root))
        t_now = t_start
        reason = None
        try:
            while True:
                rc = proc.poll()
                with open(log, "rb") as rd:
                    rd.seek(offset)
                    chunk = rd.read()
                cut = chunk.rfind(b"\n") + 1
                text = chunk[:cut].decode(errors="replace")
                offset += cut
                times = _TIME_LINE.findall(text)
                if times:
                    t_now = float(times[-1]) / t_unit
                bad = _NAN.search(text)
                if bad is not None and rc is None:
                    line = text[text.rfind("\n", 0, bad.start()) + 1:].split("\n", 1)[0]
                    reason = f"{bad.group(0)!r} in the solver log near t* = {t_now:.4g}: {line}"
                    proc.terminate()
                    proc.wait(timeout=30)
                    break
                now = time.monotonic()
                if progress is not None and (now - last_report >= progress_interval or
                                             rc is not None):
                    elapsed = now - start_wall
                    rate = (t_now - t_start) / elapsed if elapsed > 0 else 0.0
                    left = (t_end - t_now) / rate if rate > 0 else float("inf")
                    progress(f"tfm: t* = {t_now:.4g} / {t_end:g}, {rate:.3g} t*/s, "
                             f"about {left:.0f} s left")
                    last_report = now
                if rc is not None:
                    break
                time.sleep(poll)
        except BaseException:
            if proc.poll() is None:
                proc.terminate()
                try:
                    proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    proc.kill()
            raise
    if reason is not None:
        raise TfmError(f"{SOLVER} diverged: {reason}; solver log {log}")
    if proc.returncode != 0:
        tail = log.read_text(errors="replace")[-3000:]
        how = f"exit code {proc.returncode}"
        if proc.returncode < 0:
            how = f"signal {-proc.returncode}"
            if -proc.returncode == 8:
                how += " (SIGFPE: floating-point exception, e.g. NaN or sqrt of Theta < 0)"
        raise TfmError(f"{SOLVER} failed with {how} near t* = {t_now:.4g}; solver log {log}; "
                       f"its end:\n{tail}")


# --------------------------------------------------------------------------- diagnostics


@dataclass
class Snapshot:
    """Fields of one written time, nondimensional, on the ``[i, j, k]`` grid."""

    t_star: float
    alpha: NDArray[np.float64]
    velocity: NDArray[np.float64]
    theta: NDArray[np.float64]


def read_snapshot(time_dir: str | os.PathLike[str], n_cells: int, t_star: float,
                  units: Any) -> Snapshot:
    """Read ``alpha.particles``, ``U.particles`` and ``Theta.particles`` of a time directory."""
    d = Path(time_dir)
    n3 = n_cells**3
    alpha = to_grid(read_internal_field(d / "alpha.particles", n3), n_cells)
    vel = to_grid(read_internal_field(d / "U.particles", n3), n_cells) / units.velocity
    theta = to_grid(read_internal_field(d / "Theta.particles", n3), n_cells) / units.temperature
    return Snapshot(t_star, alpha, vel, theta)


def check_snapshot(snap: Snapshot, alpha_max: float) -> str | None:
    """Why ``snap`` shows divergence (NaN, ``Theta < 0``, alpha outside ``[0, alpha_max]``),
    or None."""
    for name, arr in (("alpha.particles", snap.alpha), ("U.particles", snap.velocity),
                      ("Theta.particles", snap.theta)):
        n_bad = int(np.sum(~np.isfinite(arr)))
        if n_bad:
            return f"{name} has {n_bad} NaN/inf value(s) at t* = {snap.t_star:.4g}"
    if np.min(snap.theta) < 0.0:
        return (f"Theta.particles is negative (min {np.min(snap.theta):.3g} T0) at t* = "
                f"{snap.t_star:.4g}")
    if np.min(snap.alpha) < 0.0 or np.max(snap.alpha) > alpha_max:
        return (f"alpha.particles left [0, {alpha_max}] (min {np.min(snap.alpha):.4g}, max "
                f"{np.max(snap.alpha):.4g}) at t* = {snap.t_star:.4g}")
    return None


def output_snapshots(case_dir: str | os.PathLike[str], case: RunCase, settings: TfmSettings
                     ) -> list[Snapshot]:
    """The snapshots at the output times ``0, dt_out, 2 dt_out, ... <= t_end`` (other written
    times, if any, are skipped)."""
    root = Path(case_dir)
    units = solver_units(case, settings)
    n = n_cells_per_side(case.box_length, settings.cell_size)
    snaps = []
    for t, p in _time_dirs(root):
        t_star = t / units.time
        k = round(t_star / settings.output_interval)
        if abs(t_star - k * settings.output_interval) > 1e-6 * settings.output_interval:
            continue
        if t_star > case.t_end * (1 + 1e-9):
            continue
        snaps.append(read_snapshot(p, n, k * settings.output_interval, units))
    return snaps


def diagnostics(snaps: Sequence[Snapshot], case: RunCase, settings: TfmSettings
                ) -> dict[str, NDArray[np.float64]]:
    """Time series of the diagnostics (nondimensional) from the snapshots."""
    t = np.array([s.t_star for s in snaps])
    theta = np.array([mean_theta(s.alpha, s.theta) for s in snaps])
    resolved = np.array([resolved_temperature(s.alpha, s.velocity) for s in snaps])
    volume = np.array([float(np.sum(s.alpha)) for s in snaps])
    return {
        "t_star": t,
        "Theta_mean": theta,
        "T_resolved": resolved,
        "dphi_max": np.array([(s.alpha.max() - s.alpha.min()) / case.phi for s in snaps]),
        "alpha_max": np.array([s.alpha.max() for s in snaps]),
        "alpha_min": np.array([s.alpha.min() for s in snaps]),
        "solids_volume_error": volume / volume[0] - 1.0,
    }


def run_attrs(case: RunCase, settings: TfmSettings, initial: str, n_procs: int,
              extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Attributes of a run file: every parameter, the settings and the model description."""
    units = solver_units(case, settings)
    n = n_cells_per_side(case.box_length, settings.cell_size)
    attrs: dict[str, Any] = {
        "method": "tfm",
        "phi": case.phi, "restitution": case.restitution, "re_t0": case.re_t0,
        "rho_star": case.rho_star, "box_length": case.box_length, "seed": int(case.seed),
        "replicate": int(case.replicate), "t_end": case.t_end,
        "initial": initial, "n_procs": int(n_procs), "n_cells_per_side": n,
        "solver": SOLVER, "version_openfoam": FOAM_VERSION,
        "drag_model": "Beetstra", "kinetic_theory": "kineticTheory, equilibrium off",
        "friction": "off (alphaMinFriction = alphaMax)",
        "T_ratio_definition": "mass-weighted mean Theta / its initial value Theta0",
        "T_ratio_includes_resolved": 0,
        "T_total_ratio_definition": "(mass-weighted mean Theta + T_resolved)/T0",
        "si_time_unit_s": units.time, "si_velocity_unit_m_s": units.velocity,
        "si_solid_density": units.density,
        "tfm": {k: v for k, v in asdict(settings).items()},
    }
    if extra:
        attrs.update(extra)
    return attrs


def run_dataset_from_case(case_dir: str | os.PathLike[str], case: RunCase,
                          settings: TfmSettings, initial: str, n_procs: int = 1,
                          extra_attrs: Mapping[str, Any] | None = None):  # -> xr.Dataset
    """Read the written times of a finished case into the run-output contract."""
    import xarray as xr

    from hcsflow.output import run_dataset
    from hcsflow.spectra import field_spectra_dataset

    snaps = output_snapshots(case_dir, case, settings)
    if len(snaps) < 2:
        raise TfmError(f"case {case_dir} has {len(snaps)} output time(s); need at least 2")
    for s in snaps:
        why = check_snapshot(s, settings.alpha_max)
        if why is not None:
            raise TfmError(f"the run diverged: {why} (case {case_dir})")
    diag = diagnostics(snaps, case, settings)
    spectra = xr.concat(
        [field_spectra_dataset(s.alpha, s.velocity, case.box_length, settings.n_modes)
         for s in snaps], dim="t_star")
    spectra = spectra.drop_vars([v for v in spectra.coords if v not in ("mode",)])
    theta0 = diag["Theta_mean"][0]
    ds = run_dataset(diag["t_star"], diag["Theta_mean"] / theta0, spectra,
                     dphi_max=diag["dphi_max"],
                     attrs=run_attrs(case, settings, initial, n_procs,
                                     {"Theta0": theta0, **(extra_attrs or {})}))
    extra = {
        "Theta_mean": ("T0", "solids mass-weighted mean Theta"),
        "T_resolved": ("T0", "resolved fluctuation energy sum(alpha |U - U_m|^2)/(3 sum alpha)"),
        "alpha_max": ("1", "largest cell solids fraction"),
        "alpha_min": ("1", "smallest cell solids fraction"),
        "solids_volume_error": ("1", "total solids volume relative to t* = 0, minus 1"),
    }
    for name, (unit, long_name) in extra.items():
        ds[name] = ("t_star", diag[name], {"units": unit, "long_name": long_name})
    ds["T_total_ratio"] = ("t_star", diag["Theta_mean"] + diag["T_resolved"],
                           {"units": "1", "long_name": "(mean Theta + T_resolved)/T0"})
    ds["T_theory"] = ("t_star", _theory_curve(diag["t_star"], case, settings),
                      {"units": "1", "long_name": "GTSH HCSt closed form T/T0"})
    return ds


def _theory_curve(t: NDArray[np.float64], case: RunCase, settings: TfmSettings
                  ) -> NDArray[np.float64]:
    from hcsflow import theory

    return np.asarray(theory.temperature_ratio(t, case.phi, case.restitution, case.re_t0,
                                               case.rho_star, settings.k_form,  # type: ignore
                                               settings.eps_m), dtype=float)


# --------------------------------------------------------------------------- the run


def load_initial_fields(initial: str | os.PathLike[str], case: RunCase, settings: TfmSettings
                        ) -> InitialFields:
    """``"uniform"``, or a path to an initial-state file of :mod:`hcsflow.initial`, or
    ``"particles"`` (the state generated from ``(phi, box_length, seed)``)."""
    n = n_cells_per_side(case.box_length, settings.cell_size)
    if str(initial) == "uniform":
        return uniform_fields(case.phi, n)
    if str(initial) == "particles":
        from hcsflow.initial import random_state

        pos, vel = random_state(case.phi, case.box_length, case.seed)
        return fields_from_particles(pos, vel, case.box_length, n, settings.filter_fwhm)
    from hcsflow.initial import read_initial_state

    ds = read_initial_state(initial)
    for key in ("phi", "box_length"):
        given = float(ds.attrs[key])
        want = float(getattr(case, key))
        if not math.isclose(given, want, rel_tol=1e-9):
            raise ValueError(f"initial state {initial} has {key} = {given}, the run has {want}")
    fields = fields_from_particles(ds["position"].values, ds["velocity"].values,
                                   case.box_length, n, settings.filter_fwhm)
    fields.attrs["initial_seed"] = int(ds.attrs.get("seed", case.seed))
    return fields


def default_case_dir(out: str | os.PathLike[str]) -> Path:
    """Hidden working directory beside the run file: ``.<name>.case``."""
    p = Path(out)
    return p.parent / f".{p.name}.case"


def run_tfm(case: RunCase, settings: TfmSettings, out: str | os.PathLike[str], *,
            initial: str | os.PathLike[str] = "particles", case_dir: str | os.PathLike[str]
            | None = None, n_procs: int = 1, keep_case: bool = False,
            solver_log: str | os.PathLike[str] | None = None,
            progress: Callable[[str], None] | None = print) -> Path:
    """Run one KT-TFM case and write its run file ``out`` (atomically).

    The case lives in ``case_dir`` (default :func:`default_case_dir`). If it exists with the same
    parameters (``hcsflow_case.json``), the run resumes from its latest complete time;
    with other parameters a ``ValueError`` is raised. On success the default case directory
    is removed unless ``keep_case``; on failure it stays, and the solver log is copied to
    ``solver_log`` (default ``<out>.solver.log``) before :class:`TfmError` propagates.
    """
    from hcsflow.output import write_run

    if isinstance(n_procs, bool) or not isinstance(n_procs, int) or n_procs < 1:
        raise ValueError(f"n_procs = {n_procs!r} is out of range: must be an integer >= 1")
    out = Path(out)
    root = Path(case_dir) if case_dir is not None else default_case_dir(out)
    initial_kind = "uniform" if str(initial) == "uniform" else (
        "particles" if str(initial) == "particles" else f"file:{Path(initial).name}")
    fingerprint = case_fingerprint(case, settings, initial_kind)
    fingerprint["n_procs"] = n_procs
    digest = hashlib.sha256(json.dumps(fingerprint, sort_keys=True).encode()).hexdigest()[:16]
    units = solver_units(case, settings)
    marker = root / _FINGERPRINT
    extra: dict[str, Any] = {"case_digest": digest}
    if marker.is_file():
        old = json.loads(marker.read_text())
        if old != fingerprint:
            raise ValueError(
                f"case_dir = {str(root)!r} holds a case with other parameters; remove it or "
                "choose another --case-dir"
            )
        removed = prune_incomplete_times(root)
        if progress is not None:
            progress(f"tfm: resuming {root} from t* = {latest_time(root) / units.time:.4g}"
                     + (f" (removed incomplete {removed})" if removed else ""))
        extra["resumed"] = 1
    else:
        fields = load_initial_fields(initial, case, settings)
        if root.exists() and any(root.iterdir()):
            raise ValueError(f"case_dir = {str(root)!r} exists, is not empty and is not an "
                             "hcsflow case")
        write_case(root, case, settings, fields, n_procs)
        _run_utility(["blockMesh"], root, "log.blockMesh")
        if n_procs > 1:
            _run_utility(["decomposePar", "-force"], root, "log.decomposePar")
        marker.write_text(json.dumps(fingerprint, indent=1, sort_keys=True))
        extra.update({f"initial_{k}": v for k, v in fields.attrs.items()})
    wall = time.monotonic()
    try:
        if latest_time(root) < case.t_end * units.time * (1 - 1e-9):
            run_solver(root, n_procs, units.time, case.t_end, progress=progress)
        if n_procs > 1:
            _run_utility(["reconstructPar", "-newTimes"], root, "log.reconstructPar")
        extra["solver_wall_s"] = time.monotonic() - wall
        ds = run_dataset_from_case(root, case, settings, initial_kind, n_procs, extra)
        write_run(ds, out)
    except (TfmError, ValueError, OSError):
        log = root / _SOLVER_LOG
        target = Path(solver_log) if solver_log is not None else out.with_name(
            out.name + ".solver.log")
        if log.is_file():
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(log, target)
            if progress is not None:
                progress(f"tfm: run failed; solver log kept at {target}, case kept at {root}")
        raise
    if case_dir is None and not keep_case:
        shutil.rmtree(root)
    return out


# --------------------------------------------------------------------------- figure


def plot_dphi_max(runs: Sequence[Any], labels: Sequence[str], out: str | os.PathLike[str],
                  title: str | None = None) -> Path:
    """Draw ``dphi_max(t*)`` of several run datasets (log scale) into a PNG, atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hcsflow._atomic import atomic_path

    if len(runs) != len(labels):
        raise ValueError(f"labels has {len(labels)} entries, runs has {len(runs)}")
    fig, ax = plt.subplots(figsize=(6.0, 4.0), dpi=120)
    for ds, label in zip(runs, labels, strict=True):
        ax.semilogy(ds["t_star"].values, ds["dphi_max"].values, label=label)
    ax.axhline(0.01, color="0.5", lw=0.8, ls="--", label="1% (onset threshold)")
    ax.set_xlabel("t*")
    ax.set_ylabel("dphi_max = (max alpha - min alpha)/phi")
    if title:
        ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    target = Path(out)
    with atomic_path(target) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
    return target


CLUSTERING_CASE = RunCase(phi=0.2, restitution=0.5, re_t0=30.0, box_length=12.0, t_end=30.0,
                          seed=11)
"""A case that clusters within minutes: on the 1 d grid dphi_max goes 0.23 -> 0.19 (t* = 8)
-> 0.33 (t* = 30) -> 0.56 (t* = 60), R1/R2 >> 1 throughout."""


def clustering_study(workdir: str | os.PathLike[str], png: str | os.PathLike[str],
                     case: RunCase = CLUSTERING_CASE, cell_sizes: Sequence[float] = (1.0, 0.5),
                     n_procs: int = 1, progress: Callable[[str], None] | None = print
                     ) -> list[Any]:
    """Run ``case`` from the same particle state on grids of ``cell_sizes`` (d and d/2) and
    draw their ``dphi_max(t*)`` into ``png``. Run files go to ``workdir``; returns them."""
    runs = []
    for h in cell_sizes:
        settings = TfmSettings(cell_size=h, output_interval=1.0, time_step=0.05)
        out = Path(workdir) / f"clustering_h{h:g}.nc"
        if not out.is_file():
            run_tfm(case, settings, out, n_procs=n_procs if h < 1.0 else 1, progress=progress)
        from hcsflow.output import read_run

        runs.append(read_run(out))
    plot_dphi_max(runs, [f"cells of {h:g} d ({int(round(case.box_length / h))}^3)"
                         for h in cell_sizes], png,
                  title=f"KT-TFM HCS, phi {case.phi}, e {case.restitution}, Re_T0 "
                        f"{case.re_t0:g}, L {case.box_length:g} d")
    return runs


# --------------------------------------------------------------------------- command line


def _add_case_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--phi", type=float, required=True, help="mean solids fraction, (0, 0.5)")
    p.add_argument("--restitution", type=float, required=True, help="restitution e, (0, 1]")
    p.add_argument("--re-t0", type=float, required=True, help="initial thermal Reynolds number")
    p.add_argument("--box-length", type=float, required=True, help="box side L/d")
    p.add_argument("--t-end", type=float, required=True, help="final t*")
    p.add_argument("--rho-star", type=float, default=1000.0, help="rho_s/rho_f (1000)")
    p.add_argument("--seed", type=int, default=0, help="seed of the initial particle state")
    p.add_argument("--replicate", type=int, default=0, help="replicate index (recorded)")


def _add_settings_args(p: argparse.ArgumentParser) -> None:
    d = TfmSettings()
    p.add_argument("--cell-size", type=float, default=d.cell_size,
                   help=f"cell side in d; must divide L ({d.cell_size})")
    p.add_argument("--filter-fwhm", type=float, default=d.filter_fwhm,
                   help=f"FWHM of the initial Gaussian filter in d ({d.filter_fwhm})")
    p.add_argument("--output-interval", type=float, default=d.output_interval,
                   help=f"diagnostics interval in t* ({d.output_interval})")
    p.add_argument("--time-step", type=float, default=d.time_step,
                   help=f"largest time step in t* ({d.time_step})")
    p.add_argument("--max-courant", type=float, default=d.max_courant,
                   help=f"Courant limit of the adaptive step ({d.max_courant})")
    p.add_argument("--thermal-drag", choices=THERMAL_DRAG_MODES, default=d.thermal_drag,
                   help="gtsh: correct OpenFOAM's 3 beta Theta to R_diss (default); "
                        "openfoam: leave it")
    p.add_argument("--schedule-tolerance", type=float, default=d.schedule_tolerance,
                   help="relative change of sqrt(T) per correction segment "
                        f"({d.schedule_tolerance})")
    p.add_argument("--n-modes", type=int, default=d.n_modes, help=f"spectral modes ({d.n_modes})")
    p.add_argument("--k-form", choices=["mfix_exa", "mfix"], default=d.k_form,
                   help="K(phi) form of R_diss")
    p.add_argument("--diameter", type=float, default=d.diameter, help="d in m (SI mapping)")
    p.add_argument("--gas-density", type=float, default=d.gas_density, help="rho_f in kg/m^3")
    p.add_argument("--gas-viscosity", type=float, default=d.gas_viscosity, help="mu_f in Pa s")


def _case_from_args(args: argparse.Namespace) -> RunCase:
    from hcsflow.config import ConfigError, check_case_arguments

    check_case_arguments(args)
    try:
        return RunCase(args.phi, args.restitution, args.re_t0, args.box_length, args.t_end,
                       args.rho_star, args.seed, args.replicate)
    except ValueError as err:
        raise ConfigError(str(err)) from None


def _settings_from_args(args: argparse.Namespace) -> TfmSettings:
    from hcsflow.config import ConfigError

    try:
        settings = TfmSettings(
            cell_size=args.cell_size, filter_fwhm=args.filter_fwhm,
            diameter=args.diameter, gas_density=args.gas_density,
            gas_viscosity=args.gas_viscosity, output_interval=args.output_interval,
            time_step=args.time_step, max_courant=args.max_courant,
            thermal_drag=args.thermal_drag, schedule_tolerance=args.schedule_tolerance,
            n_modes=args.n_modes, k_form=args.k_form)
        n_cells_per_side(args.box_length, settings.cell_size)
    except ValueError as err:
        raise ConfigError(str(err)) from None
    return settings


def _cmd_run(args: argparse.Namespace) -> int:
    from hcsflow.config import ConfigError

    case = _case_from_args(args)
    settings = _settings_from_args(args)
    if args.np < 1:
        raise ConfigError(f"--np = {args.np} is out of range: must be an integer >= 1")
    initial = args.initial
    if initial not in INITIAL_KINDS and not Path(initial).is_file():
        raise ConfigError(f"--initial = {initial!r} must be 'uniform', 'particles' or an "
                          "existing initial-state file")
    try:
        out = run_tfm(case, settings, args.out, initial=initial, case_dir=args.case_dir,
                      n_procs=args.np, keep_case=args.keep_case, solver_log=args.solver_log,
                      progress=lambda line: print(line, flush=True))
    except TfmError as err:
        print(f"hcsflow: tfm run failed: {err}", file=sys.stderr)
        return 1
    except ValueError as err:
        raise ConfigError(str(err)) from None
    print(f"wrote {out}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    result = benchmark(box_length=args.box_length, t_end=args.t_end, n_procs=args.np)
    print(json.dumps(result, indent=2))
    return 0


def benchmark(box_length: float = 16.0, t_end: float = 1.0, n_procs: Sequence[int] = (1, 2),
              workdir: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """Cell updates per second of the solver on the uniform-start HCS case.

    Runs the same case (phi 0.2, e 0.9, Re_T0 5, cells of 1 d) serially and with the given rank
    counts, times the solver only (not blockMesh/decomposePar), counts its time steps from the
    log, and returns ``{"n_cells", "steps", "wall_s", "cell_updates_per_s"}`` per rank count.
    Uses the particle start (a uniform start would be a trivial solve).
    """
    import tempfile

    case = RunCase(0.2, 0.9, 5.0, box_length, t_end, seed=11)
    settings = TfmSettings(output_interval=t_end / 2)
    n = n_cells_per_side(box_length, settings.cell_size)
    fields = load_initial_fields("particles", case, settings)
    units = solver_units(case, settings)
    result: dict[str, Any] = {"case": asdict(case), "n_cells": n**3, "solver": SOLVER,
                              "version_openfoam": FOAM_VERSION, "runs": []}
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        for ranks in n_procs:
            root = Path(tmp) / f"np{ranks}"
            write_case(root, case, settings, fields, ranks)
            _run_utility(["blockMesh"], root, "log.blockMesh")
            if ranks > 1:
                _run_utility(["decomposePar", "-force"], root, "log.decomposePar")
            wall = time.monotonic()
            run_solver(root, ranks, units.time, t_end, progress=None)
            wall = time.monotonic() - wall
            steps = len(_TIME_LINE.findall((root / _SOLVER_LOG).read_text(errors="replace")))
            result["runs"].append({"n_procs": ranks, "steps": steps, "wall_s": wall,
                                   "cell_updates_per_s": n**3 * steps / wall})
    return result


def register_cli(run: Any, validate: Any, bench: Any) -> None:
    """Add ``run tfm`` and ``bench tfm`` to the ``hcsflow`` command line."""
    p = run.add_parser("tfm", help="KT-TFM run (OpenFOAM reactingTwoPhaseEulerFoam)",
                       description="One KT-TFM run of the gas-solid HCS; writes a run file.")
    _add_case_args(p)
    _add_settings_args(p)
    p.add_argument("--initial", default="particles",
                   help="'particles' (the shared state of --seed, filtered), 'uniform' "
                        "(HCSt verification) or an initial-state netCDF file")
    p.add_argument("--np", type=int, default=1, help="MPI ranks (decomposePar + mpirun if > 1)")
    p.add_argument("--case-dir", type=Path, default=None,
                   help="OpenFOAM case directory to use and keep (default: hidden, beside "
                        "--out, removed on success); an existing one is resumed")
    p.add_argument("--keep-case", action="store_true", help="keep the default case directory")
    p.add_argument("--solver-log", type=Path, default=None,
                   help="where to keep the solver log on failure (default <out>.solver.log)")
    p.add_argument("--out", type=Path, required=True, help="run file (netCDF) to write")
    p.set_defaults(func=_cmd_run)

    b = bench.add_parser("tfm", help="KT-TFM solver speed, serial and parallel")
    b.add_argument("--box-length", type=float, default=16.0, help="box side L/d (16)")
    b.add_argument("--t-end", type=float, default=1.0, help="t* to run (1)")
    b.add_argument("--np", type=int, nargs="+", default=[1, 2], help="rank counts (1 2)")
    b.set_defaults(func=_cmd_bench)
