"""The GTSH closures of every cell, from :mod:`hcsflow.kinetic.gtsh` (the only module that reads
it).

For each cell, with its own solids fraction ``phi`` and granular temperature ``Theta`` (units
``d``, ``rho_s``, ``T0``) and the slip ``w = u_g - u_s`` interpolated to the cell centre (the mean
of the two faces of each component, :func:`hcsflow.backends.tfm.gtsh.operators.cell_velocity`):

* the GTSH coefficients ``hcsflow.kinetic.gtsh.gtsh_coefficients(phi, Theta, e, rho*, Re_T0, eps_m,
  k_form_code, |w|^2)`` (the slip enters through the neighbour-effect heating; 0 when the
  neighbour effect is off), in the order of :data:`hcsflow.kinetic.gtsh.COEFFICIENTS` (pressure,
  shear
  and bulk viscosity, conductivity, Dufour-like coefficient, cooling rate ``zeta_0`` and its
  ``div u`` part ``zeta_U``, thermal-drag rate ``2 gamma/m`` with the local
  ``Re_T = Re_T0 sqrt(Theta)``);
* the mean drag coefficient ``beta = hcsflow.kinetic.gtsh.mean_drag_beta(phi, |w|, rho*, Re_T0)``
  (Beetstra; drag per unit volume on the solids ``beta (u_g - u_s)``);
* the neighbour-effect source ``hcsflow.kinetic.gtsh.neighbour_source(phi, Theta, |w|^2, rho*,
  Re_T0)`` (Koch & Sangani; zero when ``neighbour_effect`` is off);
* the squared sound speed of the solids ``c^2 = dp/dphi|_Theta + (2/3) (p/phi)^2/Theta`` (the
  adiabatic speed of a granular gas, ``dp/dphi`` by a one-sided difference of ``p``), used only by
  the time-step limit.

The loop over cells is numba-compiled and calls the compiled closures of
:mod:`hcsflow.kinetic.gtsh`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from hcsflow.backends.tfm.gtsh.operators import cell_velocity
from hcsflow.kinetic import gtsh

Array = NDArray[np.float64]

#: Relative step of the one-sided difference ``dp/dphi``.
_DPHI = 1e-6


def coefficient_names() -> tuple[str, ...]:
    """:data:`hcsflow.kinetic.gtsh.COEFFICIENTS`."""
    return tuple(gtsh.COEFFICIENTS)


def k_form_code(k_form: str) -> int:
    """The code of a ``K(phi)`` form for the compiled closures
    (:data:`hcsflow.kinetic.gtsh.K_FORM_CODES`)."""
    return gtsh.K_FORM_CODES[k_form]


@dataclass(frozen=True)
class ModelConstants:
    """The scalars of the closures: restitution ``e``, ``rho*``, ``Re_T0``, ``eps_m``, the
    code of the ``K(phi)`` form, whether the neighbour effect is on, and the gas stress
    (:data:`hcsflow.kinetic.gtsh.GAS_STRESSES`)."""

    restitution: float
    rho_star: float
    re_t0: float
    eps_m: float
    k_form_code: int
    neighbour_effect: bool
    gas_stress: str = "volume_averaged"


@numba.njit(cache=True)
def _evaluate(phi, theta, slip, restitution, rho_star, re_t0, eps_m, k_form_code,
              neighbour_on, out, beta, source, sound2):  # noqa: ANN001 - numba arrays
    n = phi.shape[0]
    for i in range(n):
        for j in range(n):
            for k in range(n):
                ph = phi[i, j, k]
                th = theta[i, j, k]
                w2 = slip[0, i, j, k] ** 2 + slip[1, i, j, k] ** 2 + slip[2, i, j, k] ** 2
                beta[i, j, k] = gtsh.mean_drag_beta(ph, math.sqrt(w2), rho_star, re_t0)
                if neighbour_on:
                    source[i, j, k] = gtsh.neighbour_source(ph, th, w2, rho_star, re_t0)
                else:
                    source[i, j, k] = 0.0
                    w2 = 0.0
                c = gtsh.gtsh_coefficients(ph, th, restitution, rho_star, re_t0, eps_m,
                                           k_form_code, w2)
                for q in range(8):
                    out[q, i, j, k] = c[q]
                dph = _DPHI * ph
                c2 = gtsh.gtsh_coefficients(ph + dph, th, restitution, rho_star, re_t0, eps_m,
                                            k_form_code, w2)
                p = c[0]
                sound2[i, j, k] = (c2[0] - p) / dph + (2.0 / 3.0) * (p / ph) ** 2 / th


def cell_closures(phi: Array, theta: Array, u_s: Array, u_g: Array, model: ModelConstants
                  ) -> dict[str, Array]:
    """Every closure of every cell: the GTSH coefficients by name, ``beta``,
    ``neighbour_source`` and ``sound_speed2`` (module docstring)."""
    names = coefficient_names()
    n = phi.shape[0]
    slip = np.empty((3, n, n, n))
    cell_velocity(u_g - u_s, slip)
    out = np.empty((len(names), n, n, n))
    beta = np.empty((n, n, n))
    source = np.empty((n, n, n))
    sound2 = np.empty((n, n, n))
    _evaluate(phi, theta, slip, model.restitution, model.rho_star, model.re_t0, model.eps_m,
              model.k_form_code, model.neighbour_effect, out, beta, source, sound2)
    result = {name: out[q] for q, name in enumerate(names)}
    result.update(beta=beta, neighbour_source=source, sound_speed2=sound2)
    return result
