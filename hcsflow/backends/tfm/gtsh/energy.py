"""The granular-energy update of the GTSH solver, term by term.

Units ``d``, ``rho_s``, ``T0`` (``Theta`` per unit mass, velocities in ``sqrt(T0)``, time in
``t*``). The balance (the granular energy equation of :mod:`hcsflow.kinetic.gtsh`, per unit
volume)::

    (3/2) [d(phi Theta)/dt + div(phi u_s Theta)]
        = -(p + (3/2) phi Theta zeta_U) div u_s + tau : grad u_s - div q
          - (3/2) phi Theta zeta_0 - (3/2) phi Theta (2 gamma/m) + S_neighbour,
    q = -kappa grad Theta - mu grad phi,
    tau = eta (grad u_s + grad u_s^T) + (lambda - 2 eta/3) (div u_s) I,

with every coefficient (``p``, ``eta``, ``lambda``, ``kappa``, ``mu``, ``zeta_0``, ``zeta_U``,
``2 gamma/m``, ``S_neighbour``) evaluated with each cell's own ``phi`` and ``Theta`` at the old
time (:mod:`.closures`).

Discretisation of one step ``n -> n+1`` (first order, MFiX-like): the convective flux of
``phi Theta`` through a face is the solids volume flux of the continuity step
(``phi_t u_s^{n+1}``, :mod:`.stepping`) times the donor cell's ``Theta^n``; conduction and the
Dufour-like flux are explicit (face coefficients the mean of the two cells); viscous heating is
explicit; the sinks are implicit in ``Theta^{n+1}``:

    (3/2) (phi^{n+1} Theta^{n+1} - phi^n Theta^n)/dt
        = E - s Theta^{n+1},
    s = (3/2) phi^{n+1} (zeta_0 + 2 gamma/m) + max(W, 0)/Theta^n,
    W = (p + (3/2) phi Theta zeta_U) div u_s^{n+1},

``E`` the explicit terms plus ``max(-W, 0)`` (compression heats explicitly, expansion cools
implicitly), which keeps ``Theta`` positive under the convective and diffusive step limits.
:func:`update` returns the new ``Theta`` and every term as applied (the implicit ones with
``Theta^{n+1}``), so that ``(3/2)(phi^{n+1} Theta^{n+1} - phi^n Theta^n)/dt`` equals their sum
to round-off: the budget the tests read.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from hcsflow.backends.tfm.gtsh.operators import (
    cell_divergence,
    face_gradient,
    face_mean,
    face_upwind,
    viscous_dissipation,
)

Array = NDArray[np.float64]

#: The terms of the budget (per unit volume, units ``rho_s T0^(3/2)/d``), in this order.
TERMS: tuple[str, ...] = ("convection", "pressure_work", "viscous_heating", "conduction",
                          "dufour", "collisional_cooling", "thermal_drag", "neighbour_effect")


def update(theta: Array, phi_old: Array, phi_new: Array, u_s: Array, flux_s: Array,
           coefficients: dict[str, Array], h: float, dt: float
           ) -> tuple[Array, dict[str, Array]]:
    """``Theta^{n+1}`` and the budget of the step (module docstring).

    ``theta``, ``phi_old``: the old cell fields; ``phi_new`` after the continuity step;
    ``u_s`` the new solids face velocities and ``flux_s`` the solids volume fluxes of the
    continuity step; ``coefficients`` the cell closures of the old state (keys of
    :data:`hcsflow.kinetic.gtsh.COEFFICIENTS` and ``neighbour_source``).
    """
    n = theta.shape[0]
    shape3 = (3, n, n, n)
    faces = np.empty(shape3)
    work = np.empty(shape3)
    # convection: div(F Theta_donor), donor by the sign of the new velocity
    face_upwind(theta, u_s, faces)
    convection = np.empty_like(theta)
    cell_divergence(flux_s * faces, h, convection)
    convection *= -1.5
    # heat flux q = -kappa grad Theta - mu grad phi (face means of the coefficients)
    face_mean(coefficients["conductivity"], faces)
    face_gradient(theta, h, work)
    conduction = np.empty_like(theta)
    cell_divergence(faces * work, h, conduction)  # -div q_T = div(kappa grad Theta)
    face_mean(coefficients["dufour"], faces)
    face_gradient(phi_old, h, work)
    dufour = np.empty_like(theta)
    cell_divergence(faces * work, h, dufour)
    eta = coefficients["shear_viscosity"]
    lam = coefficients["bulk_viscosity"] - (2.0 / 3.0) * eta
    heating = np.empty_like(theta)
    viscous_dissipation(u_s, eta, lam, h, heating)
    div_u = np.empty_like(theta)
    cell_divergence(u_s, h, div_u)
    work_rate = (coefficients["pressure"]
                 + 1.5 * phi_old * theta * coefficients["cooling_divergence"]) * div_u
    neighbour = coefficients["neighbour_source"]

    explicit = (1.5 * phi_old * theta + dt * (convection + heating + conduction + dufour
                                             + neighbour + np.maximum(-work_rate, 0.0)))
    sink_collisions = 1.5 * phi_new * coefficients["cooling_rate"]
    sink_drag = 1.5 * phi_new * coefficients["thermal_drag_rate"]
    sink_work = np.maximum(work_rate, 0.0) / theta
    theta_new = explicit / (1.5 * phi_new + dt * (sink_collisions + sink_drag + sink_work))
    budget = {
        "convection": convection,
        "pressure_work": np.maximum(-work_rate, 0.0) - sink_work * theta_new,
        "viscous_heating": heating,
        "conduction": conduction,
        "dufour": dufour,
        "collisional_cooling": -sink_collisions * theta_new,
        "thermal_drag": -sink_drag * theta_new,
        "neighbour_effect": neighbour,
    }
    return theta_new, budget
