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

import json
import math
from collections.abc import Callable, Mapping, Sequence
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


# --- the two validate commands (``cfd-dem-modes``, ``dns-modes``) -------------------------------

#: Defaults of both commands: a box the CPU solves in minutes, phi of the paper's CFD-DEM point
#: and a denser one.
PHIS = (0.1, 0.3)
BOX_LENGTH = 12.0


def add_cli_arguments(parser: Any) -> None:
    """The arguments both commands share: ``--phi``, ``--box-length``, ``--wavelength``,
    ``--seed``, ``--json``."""
    parser.add_argument("--phi", type=float, nargs="+", default=list(PHIS))
    parser.add_argument("--box-length", type=float, default=BOX_LENGTH)
    parser.add_argument("--wavelength", type=float, nargs="+", default=None,
                        help="in d, dividing --box-length (default L* and L*/3)")
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--json", action="store_true")


def cli_wavelengths(args: Any) -> list[float]:
    """Check ``--phi`` and ``--box-length`` against the schema's ranges and return the
    wavelengths (``--wavelength``, or ``L*`` and ``L*/3``), each checked by
    :func:`check_mode`."""
    from hcsflow.schema import check_value

    for phi in args.phi:
        check_value("phi", phi, "--phi")
    check_value("box_length", args.box_length, "--box-length")
    wavelengths = list(args.wavelength or [args.box_length, args.box_length / 3.0])
    for wl in wavelengths:
        check_mode("shear", args.box_length, wl)
    return wavelengths


def print_records(records: Sequence[Mapping[str, Any]], as_json: bool,
                  extra: Callable[[Mapping[str, Any]], str] = lambda r: "") -> None:
    """One JSON list (``as_json``), or a line per record (``extra`` appends to each)."""
    if as_json:
        print(json.dumps(list(records)))
        return
    for r in records:
        print(f"{r['mode']:10s} phi {r['phi']:.3f} L* {r['box_length']:g} lambda "
              f"{r['wavelength']:g}: P/P_rest {r['power_ratio']:.4f} (continuum "
              f"{r['continuum_ratio']:.4f}), {r['steps']} steps{extra(r)}")
