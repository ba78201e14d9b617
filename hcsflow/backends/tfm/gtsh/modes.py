"""Seeded linear modes of the GTSH solver, measured against :mod:`hcsflow.kinetic.linear_stability`.

A mode of wavenumber ``k = 2 pi/L*`` along ``x`` (the box's first mode) is seeded at small
amplitude on the uniform HCSt at ``t* = t_start`` (0, or a late time such as 100 where the
thermal drag rivals the collisions: the uniform state then has the HCSt temperature
``theta(t_start)`` of :func:`hcsflow.kinetic.linear_stability.hcst_theta`) and the solver
is advanced to a list of times; at each one the mode's physical Fourier amplitude is projected
out of the cell (or face) fields:

* ``transverse`` (shear, vortex): ``u_s,y = A sin(k x)`` (faces of ``y`` sit at the cell
  centres in ``x``), gas at rest; amplitude ``velocity`` of ``u_s,y``;
* ``longitudinal`` (clustering): the dominant eigenvector of the longitudinal matrix
  (:func:`hcsflow.kinetic.linear_stability.longitudinal_seed`): ``phi = phi0 + A cos(k x)``,
  ``Theta = 1 + dtheta cos(k x)``, ``u_s,x = w sin(k x)`` on the ``x`` faces (at
  ``x + h/2``), gas ``u_g,x = -phi0 u_s,x/(1 - phi0)``; amplitudes ``solids_fraction``,
  ``temperature``, ``velocity``. A density-only seed would also excite the two sound modes,
  whose oscillation hides the rate of the clustering mode.

:func:`measure_mode` returns the solver's amplitudes beside those of
:func:`hcsflow.kinetic.linear_stability.integrate_mode` integrated from the same seed, and the mean
rates ``ln(A(t2)/A(t1))/(t2 - t1)`` of both.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hcsflow.backends.tfm.settings import TfmSettings, n_cells_per_side
from hcsflow.case import RunCase


@dataclass(frozen=True)
class ModeMeasurement:
    """Amplitudes of one seeded mode: ``t_star``; ``simulated`` and ``theory`` by field."""

    mode: str
    k: float
    t_star: NDArray[np.float64]
    simulated: dict[str, NDArray[np.float64]]
    theory: dict[str, NDArray[np.float64]]

    def rates(self, field: str, t1: float, t2: float) -> tuple[float, float]:
        """``(simulated, theory)`` mean rates ``ln(A(t2)/A(t1))/(t2 - t1)`` of ``field``
        (``t1``, ``t2`` among the measured times), in ``1/t*``."""
        i, j = (int(np.argmin(np.abs(self.t_star - t))) for t in (t1, t2))
        dt = self.t_star[j] - self.t_star[i]
        out = []
        for amps in (self.simulated, self.theory):
            a = np.abs(amps[field])
            out.append(float(math.log(a[j] / a[i]) / dt))
        return out[0], out[1]


def seeded_state(mode: str, case: RunCase, settings: TfmSettings, amplitude: float,
                 t_start: float = 0.0):
    """The uniform HCSt at ``t* = t_start`` with one seeded mode (module docstring); returns
    the :class:`.state.FlowState` and the physical amplitudes of the seed (the ``initial`` of
    :func:`hcsflow.kinetic.linear_stability.integrate_mode`)."""
    from hcsflow.backends.tfm.gtsh.state import FlowState
    from hcsflow.kinetic import gtsh, linear_stability

    n = n_cells_per_side(case.box_length, settings.cell_size)
    h = case.box_length / n
    k = 2.0 * math.pi / case.box_length
    x = (np.arange(n) + 0.5) * h
    params = gtsh.GtshParameters(case.restitution, case.rho_star, case.re_t0, settings.eps_m,
                                 settings.k_form, gas_stress=settings.gas_stress)
    theta0 = float(linear_stability.hcst_theta(t_start, case.phi, params)) if t_start else 1.0
    phi = np.full((n, n, n), case.phi)
    theta = np.full((n, n, n), theta0)
    u_s = np.zeros((3, n, n, n))
    u_g = np.zeros((3, n, n, n))
    if mode == "transverse":
        u_s[1] = amplitude * np.sin(k * x)[:, None, None]
        return (FlowState(phi, theta, u_s, u_g, np.zeros((n, n, n)), t_star=t_start),
                (amplitude, 0.0))
    if mode != "longitudinal":
        raise ValueError(f"mode = {mode!r} is not allowed: must be 'transverse' or "
                         "'longitudinal'")
    dphi, dtheta, w = linear_stability.longitudinal_seed(k, case.phi, params, t_star=t_start,
                                                         amplitude=amplitude)
    phi += dphi * np.cos(k * x)[:, None, None]
    theta += dtheta * np.cos(k * x)[:, None, None]
    u_s[0] = w * np.sin(k * (x + 0.5 * h))[:, None, None]
    u_g[0] = -case.phi / (1.0 - case.phi) * u_s[0]
    return (FlowState(phi, theta, u_s, u_g, np.zeros((n, n, n)), t_star=t_start),
            (dphi, dtheta, w))


def _project(values: NDArray[np.float64], basis: NDArray[np.float64]) -> float:
    """Fourier amplitude of ``values`` (n, n, n) on ``basis(x)``, averaged over ``y``, ``z``."""
    line = values.mean(axis=(1, 2))
    return float(2.0 * np.sum(line * basis) / line.size)


def measure_mode(mode: str, case: RunCase, settings: TfmSettings, times: Sequence[float],
                 amplitude: float = 1e-4) -> ModeMeasurement:
    """Seed ``mode`` (amplitude of ``u_s,y`` or of ``dphi``) at ``t* = times[0]``, run the
    GTSH solver to each of ``times`` (``t*``, increasing) and integrate the linear theory
    alike."""
    from hcsflow.backends.tfm.gtsh.run import advance_to, model_constants, numerics
    from hcsflow.backends.tfm.gtsh.stepping import Stepper
    from hcsflow.kinetic import gtsh, linear_stability

    t = np.asarray(times, dtype=float)
    state, seed = seeded_state(mode, case, settings, amplitude, t_start=float(t[0]))
    n = state.n
    h = case.box_length / n
    k = 2.0 * math.pi / case.box_length
    x = (np.arange(n) + 0.5) * h
    stepper = Stepper(n, model_constants(case, settings), numerics(case, settings))
    fields = ("velocity",) if mode == "transverse" else (
        "solids_fraction", "temperature", "velocity")
    sim: dict[str, list[float]] = {f: [] for f in fields}
    for t_next in t:
        if t_next > state.t_star:
            state, _ = advance_to(state, stepper, float(t_next))
        if mode == "transverse":
            sim["velocity"].append(_project(state.u_s[1], np.sin(k * x)))
        else:
            sim["solids_fraction"].append(_project(state.phi, np.cos(k * x)))
            sim["temperature"].append(_project(state.theta, np.cos(k * x)))
            sim["velocity"].append(_project(state.u_s[0], np.sin(k * (x + 0.5 * h))))
    params = gtsh.GtshParameters(case.restitution, case.rho_star, case.re_t0, settings.eps_m,
                                 settings.k_form, gas_stress=settings.gas_stress)
    hist = linear_stability.integrate_mode(k, float(t[-1]), case.phi, params, mode,
                                           initial=seed, t_eval=t, t_start=float(t[0]))
    return ModeMeasurement(mode, k, t, {f: np.array(v) for f, v in sim.items()},
                           {f: hist.amplitudes[f] for f in fields})
