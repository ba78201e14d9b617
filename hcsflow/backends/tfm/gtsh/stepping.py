"""One time step of the GTSH two-fluid model, and the adaptive step size.

Units ``d``, ``rho_s``, ``T0``: gas density ``rho_g = 1/rho*``, gas viscosity
``mu_g = 1/(rho* Re_T0)``. The equations (solids ``phi``, ``u_s``, ``Theta``; gas
``eps = 1 - phi``, ``u_g``, ``p_g``; both phases incompressible)::

    d phi/dt + div(phi u_s) = 0,                       div(phi u_s + eps u_g) = 0,
    phi (du_s/dt + u_s . grad u_s) = -phi grad p_g - grad p + div tau_s + beta (u_g - u_s),
    rho_g eps (du_g/dt + u_g . grad u_g) = -eps grad p_g + div tau_g - beta (u_g - u_s),
    tau_s = eta (grad u_s + grad u_s^T) + (lambda - 2 eta/3) (div u_s) I,
    tau_g = eps mu_g (grad u_g + grad u_g^T - (2/3) (div u_g) I)   (volume-averaged; the
            default ``gas_stress``), or without the ``eps`` (``gas_stress = "mfix"``, MFiX's),

and the granular energy equation of :mod:`.energy`: the balance equations of
:mod:`hcsflow.kinetic.gtsh`;
``p``, ``eta``, ``lambda`` and ``beta`` are the GTSH closures of each cell (:mod:`.closures`).

One step ``n -> n+1`` of size ``dt`` (:meth:`Stepper.step`; first-order, semi-implicit as
MFiX):

1. closures of every cell from ``phi^n``, ``Theta^n`` and the slip ``u_g^n - u_s^n``;
2. explicit predictors on the faces: upwind advection (advective form, with the face mass
   fluxes ``phi_t u_s^n`` and ``rho_g (1 - phi_t) u_g^n``, ``phi_t`` the donor-cell
   ``phi`` of each face by the sign of ``u_s^n``), the solids-pressure gradient, both viscous
   stresses; inertia ``phi_m`` and ``rho_g (1 - phi_m)``, ``phi_m`` the face mean;
3. the implicit drag and gas-pressure projection of :mod:`.projection`: mixture continuity
   holds to the solver's tolerance at the new time;
4. the solids continuity ``phi^{n+1} = phi^n - dt div(phi_t u_s^{n+1})`` (conservative: the
   solids volume is kept to round-off);
5. the granular energy (:func:`.energy.update`).

A step that leaves ``phi`` outside ``(0, alpha_max)`` or makes ``Theta <= 0`` or anything
non-finite is rejected (:class:`StepRejected`) and retried with half the step by the caller.

Step size (:meth:`Stepper.stable_time_step`): the smallest of ``time_step`` (the settings'
largest step), the convective limit ``cfl h / max(sum_a |u_s,a| + c)`` (``c`` the solids sound
speed of :mod:`.closures`) and ``cfl h / max(sum_a |u_g,a|)``, and the explicit-diffusion
limit ``D h^2 / nu_max`` with ``nu_max`` the largest of ``(4/3 eta + lambda)/phi``,
``kappa/(1.5 phi)`` and ``(4/3) mu_g/(rho_g (1 - phi))``; ``cfl = max_courant`` and
``D = max_diffusion_number`` (``1/6`` is the forward-Euler bound of a 3D Laplacian).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hcsflow.backends.tfm.gtsh import energy
from hcsflow.backends.tfm.gtsh.closures import ModelConstants, cell_closures
from hcsflow.backends.tfm.gtsh.operators import (
    advection,
    cell_divergence,
    face_gradient,
    face_mean,
    face_upwind,
    stress_divergence,
)
from hcsflow.backends.tfm.gtsh.projection import (
    PressureSolver,
    ProjectionError,
    couple,
    project,
)
from hcsflow.backends.tfm.gtsh.state import FlowState
from hcsflow.kinetic.gtsh import check_gas_stress

Array = NDArray[np.float64]


class StepRejected(RuntimeError):
    """A step left the admissible states (the message says how); retry with a smaller one."""


@dataclass(frozen=True)
class Numerics:
    """The numerical choices of a run: cell size ``h`` (``d``), ``cfl`` (``max_courant``),
    ``diffusion_number``, ``time_step_max`` (``t*``), the pressure ``tolerance`` and the
    solids-fraction bound ``alpha_max``."""

    h: float
    cfl: float
    diffusion_number: float
    time_step_max: float
    tolerance: float
    alpha_max: float


@dataclass
class StepInfo:
    """What one accepted step did: the pressure iterations, the largest mixture divergence
    left (``max |div(phi_t u_s + (1 - phi_t) u_g)|`` times ``dt``, a volume fraction), and the
    energy budget (:data:`.energy.TERMS`)."""

    pressure_iterations: int
    divergence_dt: float
    budget: dict[str, Array]


class Stepper:
    """Advances a :class:`~.state.FlowState` on ``n^3`` cells (module docstring)."""

    def __init__(self, n: int, model: ModelConstants, numerics: Numerics) -> None:
        self.n = int(n)
        self.model = model
        self.numerics = numerics
        self.rho_g = 1.0 / model.rho_star
        self.mu_g = 1.0 / (model.rho_star * model.re_t0)
        self.pressure = PressureSolver(self.n, numerics.h, numerics.tolerance)
        check_gas_stress(model.gas_stress)
        self._eps_in_stress = model.gas_stress == "volume_averaged"
        self._mu_gas = np.full((self.n,) * 3, self.mu_g)
        self._lam_gas = np.full((self.n,) * 3, -2.0 / 3.0 * self.mu_g)

    def closures(self, state: FlowState) -> dict[str, Array]:
        """The cell closures of ``state`` (:func:`.closures.cell_closures`)."""
        return cell_closures(state.phi, state.theta, state.u_s, state.u_g, self.model)

    def stable_time_step(self, state: FlowState, clos: dict[str, Array]) -> tuple[float, str]:
        """The largest step the limits allow and the name of the limit that sets it."""
        h = self.numerics.h
        cfl = self.numerics.cfl
        speed_s = np.sqrt(np.maximum(clos["sound_speed2"], 0.0))
        speed_g = np.zeros_like(state.phi)
        for a in range(3):
            us = np.abs(state.u_s[a])
            ug = np.abs(state.u_g[a])
            speed_s += np.maximum(us, np.roll(us, 1, axis=a))
            speed_g += np.maximum(ug, np.roll(ug, 1, axis=a))
        nu_s = np.maximum(
            (4.0 / 3.0 * clos["shear_viscosity"] + clos["bulk_viscosity"]) / state.phi,
            clos["conductivity"] / (1.5 * state.phi))
        nu_g = 4.0 / 3.0 * self.mu_g / (self.rho_g * (1.0 - float(np.max(state.phi))))
        nu = max(float(np.max(nu_s)), nu_g)
        limits = {
            "time_step": self.numerics.time_step_max,
            "courant_solids": cfl * h / max(float(np.max(speed_s)), 1e-300),
            "courant_gas": cfl * h / max(float(np.max(speed_g)), 1e-300),
            "diffusion": self.numerics.diffusion_number * h * h / nu,
        }
        name = min(limits, key=limits.__getitem__)
        return limits[name], name

    def step(self, state: FlowState, clos: dict[str, Array], dt: float
             ) -> tuple[FlowState, StepInfo]:
        """The state after one step of ``dt`` from ``state`` (module docstring), and what the
        step did; raises :class:`StepRejected` for an inadmissible result."""
        n = self.n
        h = self.numerics.h
        rho_g = self.rho_g
        shape3 = (3, n, n, n)
        phi = state.phi
        phi_m = np.empty(shape3)
        face_mean(phi, phi_m)
        phi_t = np.empty(shape3)
        face_upwind(phi, state.u_s, phi_t)
        eps_m = 1.0 - phi_m

        # 2. explicit predictors
        work = np.empty(shape3)
        rhs = np.empty(shape3)
        div = np.empty_like(phi)
        advection(state.u_s, phi_t * state.u_s, h, work)
        rhs[:] = -work
        face_gradient(clos["pressure"], h, work)
        rhs -= work
        eta = clos["shear_viscosity"]
        cell_divergence(state.u_s, h, div)
        stress_divergence(state.u_s, eta, clos["bulk_viscosity"] - (2.0 / 3.0) * eta, div, h,
                          work)
        rhs += work
        us_star = state.u_s + (dt / phi_m) * rhs

        advection(state.u_g, rho_g * (1.0 - phi_t) * state.u_g, h, work)
        rhs[:] = -work
        cell_divergence(state.u_g, h, div)
        if self._eps_in_stress:  # the cell's eps = 1 - phi in the gas stress
            np.multiply(1.0 - state.phi, self.mu_g, out=self._mu_gas)
            np.multiply(self._mu_gas, -2.0 / 3.0, out=self._lam_gas)
        stress_divergence(state.u_g, self._mu_gas, self._lam_gas, div, h, work)
        rhs += work
        ug_star = state.u_g + (dt / (rho_g * eps_m)) * rhs

        # 3. implicit drag and the gas-pressure projection
        beta_f = np.empty(shape3)
        face_mean(clos["beta"], beta_f)
        coupled = couple(us_star, ug_star, phi_m, phi_t, beta_f, rho_g, dt)
        try:
            u_s, u_g, p_g = project(coupled, self.pressure, state.p_g)
        except ProjectionError as err:
            raise StepRejected(str(err)) from None

        # 4. solids continuity
        flux_s = phi_t * u_s
        cell_divergence(flux_s, h, div)
        phi_new = phi - dt * div
        mixture = np.empty_like(phi)
        cell_divergence(flux_s + (1.0 - phi_t) * u_g, h, mixture)

        # 5. granular energy
        theta_new, budget = energy.update(state.theta, phi, phi_new, u_s, flux_s, clos, h, dt)

        new = FlowState(phi_new, theta_new, u_s, u_g, p_g, state.t_star + dt, state.steps + 1,
                        state.rejected, state.removed_solids.copy(), state.removed_gas.copy(),
                        state.drift_largest)
        why = self.inadmissible(new)
        if why is not None:
            raise StepRejected(why)
        info = StepInfo(self.pressure.last_iterations, float(np.max(np.abs(mixture))) * dt,
                        budget)
        return new, info

    def inadmissible(self, state: FlowState) -> str | None:
        """Why ``state`` cannot be accepted (non-finite values, ``phi`` outside
        ``(0, alpha_max)``, ``Theta <= 0``), or None."""
        for name in ("phi", "theta", "u_s", "u_g", "p_g"):
            arr = getattr(state, name)
            bad = int(np.sum(~np.isfinite(arr)))
            if bad:
                return f"{name} has {bad} NaN/inf value(s)"
        lo, hi = float(state.phi.min()), float(state.phi.max())
        if lo <= 0.0 or hi >= self.numerics.alpha_max:
            return (f"phi left (0, alpha_max = {self.numerics.alpha_max}): min {lo:.4g}, "
                    f"max {hi:.4g}")
        t_min = float(state.theta.min())
        if t_min <= 0.0:
            return f"Theta <= 0 in {int(np.sum(state.theta <= 0.0))} cell(s) (min {t_min:.3g})"
        return None
