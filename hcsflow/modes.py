"""Prescribed velocity modes of the particles, and how a gas coupling damps them.

A check of a gas coupling where the answer does not depend on a collision model: the particles of
a random state (the shared initial state, :mod:`hcsflow.initial`) are held in place and given a
velocity mode of wavenumber ``k = 2 pi/lambda`` along ``x`` (``lambda`` dividing ``L*``),

- ``shear`` (vortex-like): ``v_i = A sin(k x_i) e_y``;
- ``compaction`` (clustering-like): ``v_i = A sin(k x_i) e_x``,

less their mean over the particles (so that no net momentum is given: a random state's
``sum sin(k x_i)`` is not zero),

and the gas is run to its steady response. The measure is the power the gas takes from the
particles (drag plus the pressure-gradient force), ``P = -sum_i F_i . v_i``, over the power of
the same particles in gas at rest by the mean drag law, ``P_rest = sum_i 3 pi mu d (1-phi)
F(phi, 0) |v_i|^2`` (Beetstra's ``F`` at the box's ``phi``): :func:`power_at_rest`. The same
ratio means the same in every method (:func:`record`).

The continuum value (:func:`continuum_ratio`): the two-fluid equations of the CFD-DEM's gas
(superficial velocity ``j = eps u``, viscous stress ``mu lap j``, mean drag ``beta (v - u)``
with ``beta = 18 mu eps phi F/d^2``, mixture continuity ``div(eps u + phi v) = 0``) linearised
about uniform ``phi``, in steady state:

- shear (``k . v = 0``, no pressure): ``mu k^2 j = beta (v - j/eps)``, so the slip is
  ``eps mu k^2 v/(eps mu k^2 + beta)`` and ``P/P_rest = k^2 d^2/(k^2 d^2 + 18 phi F)``;
- compaction: continuity forces the counterflow ``u = -phi v/eps``, the slip ``v/eps``; the gas
  momentum balance gives ``eps grad p = beta v/eps + mu phi k^2 v``, and with the
  pressure-gradient force ``-phi grad p`` on the particles ``P/P_rest = (1 + phi k^2 d^2/(18
  F))/eps^2``; without it (the drag alone) ``1/eps``.

Units are the case's (``d = rho_s = sqrt(T0) = 1``); the amplitude ``A`` is small enough that
the drag is in its Stokes regime.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from hcsflow.kinetic import hcst

#: The modes: name -> the velocity component that carries it (0: along k, 1: across k).
MODES: dict[str, int] = {"shear": 1, "compaction": 0}
#: Default amplitude of the mode, in sqrt(T0): its Reynolds number is about 1e-3 Re_T0.
AMPLITUDE = 1e-3


def check_mode(mode: str, box_length: float, wavelength: float) -> None:
    """ValueError unless ``mode`` is known and ``wavelength`` divides ``box_length``."""
    if mode not in MODES:
        raise ValueError(f"mode = {mode!r} is not one of {list(MODES)}")
    ratio = box_length / wavelength
    if not (wavelength > 0 and ratio >= 1.0 - 1e-9 and abs(ratio - round(ratio)) < 1e-9):
        raise ValueError(f"wavelength = {wavelength:g} must divide box_length = "
                         f"{box_length:g} (L*/1, L*/2, ...)")


def mode_velocities(positions: np.ndarray, box_length: float, mode: str, wavelength: float,
                    amplitude: float = AMPLITUDE) -> np.ndarray:
    """The particles' velocities (N, 3) of the mode (module doc)."""
    check_mode(mode, box_length, wavelength)
    k = 2.0 * math.pi / wavelength
    v = np.zeros((positions.shape[0], 3))
    wave = amplitude * np.sin(k * positions[:, 0])
    v[:, MODES[mode]] = wave - wave.mean()
    return v


def power_at_rest(velocities: np.ndarray, phi: float, mu: float, diameter: float = 1.0
                  ) -> float:
    """``sum_i 3 pi mu d (1-phi) F(phi, 0) |v_i|^2``: the power the mean drag law takes from
    the particles in gas at rest (units of ``mu`` and ``v``)."""
    stokes = 3.0 * math.pi * mu * diameter * (1.0 - phi) * float(hcst.beetstra_drag(phi, 0.0))
    return stokes * float(np.sum(velocities * velocities))


def continuum_ratio(mode: str, phi: float, wavelength: float, pressure_force: bool = True
                    ) -> float:
    """``P/P_rest`` of the two-fluid continuum (module doc), ``wavelength`` in ``d``."""
    if mode not in MODES:
        raise ValueError(f"mode = {mode!r} is not one of {list(MODES)}")
    f = float(hcst.beetstra_drag(phi, 0.0))
    kd2 = (2.0 * math.pi / wavelength) ** 2
    eps = 1.0 - phi
    if mode == "shear":
        return kd2 / (kd2 + 18.0 * phi * f)
    if not pressure_force:
        return 1.0 / eps
    return (1.0 + phi * kd2 / (18.0 * f)) / (eps * eps)


def record(method: str, mode: str, phi: float, box_length: float, wavelength: float,
           settings: Mapping[str, Any], power_ratio: float, pressure_force: bool = True,
           **extra: Any) -> dict[str, Any]:
    """One result: ``{"method", "mode", "phi", "box_length", "wavelength", "settings",
    "power_ratio", "continuum_ratio", ...}`` (``extra`` appended)."""
    return {"method": method, "mode": mode, "phi": float(phi), "box_length": float(box_length),
            "wavelength": float(wavelength), "settings": dict(settings),
            "power_ratio": float(power_ratio),
            "continuum_ratio": continuum_ratio(mode, phi, wavelength, pressure_force), **extra}
