"""Unit systems of the solvers: the nondimensional case in LIGGGHTS' and OpenFOAM's units.

The case is nondimensional in the particle diameter ``d``, the particle density ``rho_s`` and
the initial granular temperature ``T0``; a solver's system fixes its values of ``d``, ``rho_s``
and ``sqrt(T0)``, and every other scale follows (``time = d/sqrt(T0)``, ``mass = rho_s d^3``,
``force = rho_s d^2 T0``, ...). The gas follows from ``rho* = rho_s/rho_f`` and
``Re_T0 = rho_f d sqrt(T0)/mu_f``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hcsflow._checks import check_positive, scalar_or_array

#: Units of the nondimensional time ``t* = t sqrt(T0)/d`` in every file.
T_STAR_UNITS = "d/sqrt(T0)"
#: Relative tolerance by which the last output time may fall short of ``t_end`` (float round-off
#: of accumulated time steps; anything larger means the run did not reach its end).
T_END_RTOL = 1e-9


def fwhm_to_sigma(fwhm: float) -> float:
    """Standard deviation of a Gaussian of full width at half maximum ``fwhm``:
    ``sigma = fwhm / (2 sqrt(2 ln 2))`` (same units; the kernels of both particle-to-grid
    filters, :mod:`hcsflow.backends.tfm.filter` and :mod:`hcsflow.backends.cfd_dem.gas`)."""
    return fwhm / (2.0 * math.sqrt(2.0 * math.log(2.0)))


def sigma_to_fwhm(sigma: float) -> float:
    """Full width at half maximum of a Gaussian of standard deviation ``sigma`` (the inverse
    of :func:`fwhm_to_sigma`)."""
    return sigma * (2.0 * math.sqrt(2.0 * math.log(2.0)))


@dataclass(frozen=True)
class SolverUnits:
    """A mapping between the nondimensional case and one solver's unit system.

    ``length``, ``density`` and ``velocity`` are the solver's values of ``d``, ``rho_s`` and
    ``sqrt(T0)``; derived scales: ``time = length/velocity``, ``mass = density length^3``.
    ``gas_density`` is ``rho_f = rho_s/rho*`` and ``gas_viscosity`` is
    ``mu_f = rho_f d sqrt(T0)/Re_T0``, both in the solver's units.
    """

    system: str
    length: float
    density: float
    velocity: float
    gas_density: float
    gas_viscosity: float

    @property
    def time(self) -> float:
        return self.length / self.velocity

    @property
    def mass(self) -> float:
        return self.density * self.length**3

    @property
    def temperature(self) -> float:
        """Granular temperature scale ``T0`` (velocity squared)."""
        return self.velocity**2

    def to_solver(self, value: ArrayLike, dimension: str) -> float | NDArray[np.float64]:
        """Convert a nondimensional ``value`` of the given ``dimension`` to solver units.

        ``dimension`` is one of ``length``, ``time``, ``velocity``, ``temperature``, ``mass``,
        ``density``, ``force``, ``pressure``, ``viscosity``, ``stiffness``, ``damping``.
        """
        return scalar_or_array(np.asarray(value, dtype=float) * self._scale(dimension))

    def from_solver(self, value: ArrayLike, dimension: str) -> float | NDArray[np.float64]:
        """Inverse of :meth:`to_solver`."""
        return scalar_or_array(np.asarray(value, dtype=float) / self._scale(dimension))

    def _scale(self, dimension: str) -> float:
        d, rho, v = self.length, self.density, self.velocity
        scales = {
            "length": d,
            "time": d / v,
            "velocity": v,
            "temperature": v**2,
            "mass": rho * d**3,
            "density": rho,
            "force": rho * d**2 * v**2,
            "pressure": rho * v**2,
            "viscosity": rho * d * v,
            "stiffness": rho * d * v**2,  # force per length
            "damping": rho * d**2 * v,  # force per velocity
        }
        try:
            return scales[dimension]
        except KeyError:
            raise ValueError(
                f"dimension = {dimension!r} is not known: must be one of {sorted(scales)}"
            ) from None

    def as_dict(self) -> dict[str, float | str]:
        return asdict(self)


def lj_units(re_t0: float, rho_star: float = 1000.0) -> SolverUnits:
    """LIGGGHTS ``units lj``: ``d = rho_s = sqrt(T0) = 1``, so lj time is ``t*`` directly.

    Gas: ``rho_f = 1/rho*``, ``mu_f = 1/(rho* Re_T0)``.
    """
    check_positive("re_t0", re_t0)
    check_positive("rho_star", rho_star)
    rho_f = 1.0 / rho_star
    return SolverUnits("lj", 1.0, 1.0, 1.0, rho_f, rho_f / re_t0)


DEFAULT_SI_DIAMETER = 1.0e-4
"""Default particle diameter for OpenFOAM's SI units, m (100 micrometre)."""
DEFAULT_SI_GAS_DENSITY = 1.2
"""Default gas density for OpenFOAM's SI units, kg/m^3 (air near 20 C, 1 atm)."""
DEFAULT_SI_GAS_VISCOSITY = 1.8e-5
"""Default gas viscosity for OpenFOAM's SI units, Pa s (air near 20 C)."""


def si_units(
    re_t0: float,
    rho_star: float = 1000.0,
    diameter: float = DEFAULT_SI_DIAMETER,
    gas_density: float = DEFAULT_SI_GAS_DENSITY,
    gas_viscosity: float = DEFAULT_SI_GAS_VISCOSITY,
) -> SolverUnits:
    """SI units for OpenFOAM: the gas (``rho_f``, ``mu_f``) and ``d`` are chosen, the rest follows.

    Documented choice: air (``rho_f = 1.2 kg/m^3``, ``mu_f = 1.8e-5 Pa s``) and ``d = 100 um``.
    Then ``rho_s = rho* rho_f`` and ``sqrt(T0) = Re_T0 mu_f/(rho_f d)`` (0.75 m/s at Re_T0 = 5).
    Only the dimensionless groups matter; these values only set the size of the numbers.
    """
    for name, val in (("re_t0", re_t0), ("rho_star", rho_star), ("diameter", diameter),
                      ("gas_density", gas_density), ("gas_viscosity", gas_viscosity)):
        check_positive(name, val)
    velocity = re_t0 * gas_viscosity / (gas_density * diameter)
    return SolverUnits("SI", diameter, rho_star * gas_density, velocity, gas_density, gas_viscosity)
