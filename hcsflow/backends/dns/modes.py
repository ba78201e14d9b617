"""``hcsflow validate dns-modes``: how the resolved fluid damps a prescribed velocity mode of
the spheres (:mod:`hcsflow.modes`), the reference the CFD-DEM coupling is judged by.

The spheres of the shared initial state of ``(phi, L*, seed, replicate)``, at the run's input
radius (:func:`.radius.run_radii`: hydrodynamic radius ``d/2``), are held in place with the
mode's velocities as moving walls (link bounce-back with the wall velocity, the DNS's own); the
fluid (``nu = 1/6``, lattice density 1) runs to steady state, until the power
``P = -sum_i F_i . V_i`` of the momentum-exchange forces (drag and pressure, resolved) changes
by less than ``tol`` (1e-4) over ``check_every`` steps. (Moving-wall bounce-back on spheres that
do not move leaks fluid mass slowly, 1e-6 of it per 100 steps at L* 4, which drifts the power
by about as much; the record keeps the mass change. The fluid's mean velocity settles where the
forces on the spheres balance, so no drift is removed.) ``P/P_rest`` with ``P_rest`` the mean drag
law's power in fluid at rest (:func:`hcsflow.modes.power_at_rest`, ``mu = nu``, ``d`` the
resolution) is what :mod:`.cfd_dem.modes` reports for the CFD-DEM. Velocities are small (lattice
Mach 1e-4), the flow is Stokes flow.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from hcsflow import modes
from hcsflow.backends.dns.radius import run_radii
from hcsflow.backends.dns.solver import Simulation
from hcsflow.initial import initial_state_dataset

#: Default resolution (phi and the box: :data:`hcsflow.modes.PHIS`, `BOX_LENGTH`).
RESOLUTION = 6
NU = 1.0 / 6.0
#: Lattice velocity of the mode's amplitude.
LATTICE_AMPLITUDE = 1e-4


def measure(phi: float, box_length: float, mode: str, wavelength: float, *,
            resolution: int = RESOLUTION, seed: int = 2026, replicate: int = 0,
            tol: float = 1e-4, check_every: int | None = None, max_steps: int = 100_000,
            positions: np.ndarray | None = None) -> dict[str, Any]:
    """The record of :func:`hcsflow.modes.record` for one mode (module doc). ``positions`` (in
    ``d``): instead of the shared state's."""
    modes.check_mode(mode, box_length, wavelength)
    if positions is None:
        state = initial_state_dataset(phi, box_length, seed, replicate)
        positions = state["position"].values
        phi = float(state.attrs["phi_realised"])
    res = int(resolution)
    n = int(round(box_length * res))
    if abs(n - box_length * res) > 1e-9:
        raise ValueError(f"box_length = {box_length:g} at resolution {res} is not a whole "
                         "number of nodes")
    radii = run_radii(res)
    v_d = modes.mode_velocities(positions, box_length, mode, wavelength, amplitude=1.0)
    v = LATTICE_AMPLITUDE * v_d
    radius = radii["input_radius"] * res
    # The same spheres at rest: spheres whose solid maps touch (gaps below about a node) feel a
    # static pair force from the links between them that no fluid node closes (measured: up to
    # 1.06 lattice units at phi 0.1, equal and opposite in each pair); it does not depend on
    # the mode and is taken out of the mode's force.
    rest_sim = Simulation((n, n, n), positions * res, np.zeros_like(v), radius=radius, nu=NU,
                          contact_radius=0.5 * res, fixed=True)
    rest_sim.run(2)
    static = np.asarray(rest_sim.hydro_force).copy()
    del rest_sim
    sim = Simulation((n, n, n), positions * res, v, radius=radius, nu=NU,
                     contact_radius=0.5 * res, fixed=True)
    if check_every is None:  # a tenth of the viscous time of the wavelength
        check_every = max(50, int(0.1 * (wavelength * res / (2 * math.pi)) ** 2 / NU))
    power, previous, t0 = math.nan, math.nan, time.perf_counter()
    mass0 = sim.fluid_totals()[0]
    while sim.step_count < max_steps:
        sim.run(check_every)
        power = -float(np.sum((np.asarray(sim.hydro_force) - static) * v))
        if math.isfinite(previous) and abs(power - previous) <= tol * abs(power):
            break
        previous = power
    rest = modes.power_at_rest(v, phi, NU, diameter=float(res))
    return modes.record(
        "dns", mode, phi, box_length, wavelength,
        {"resolution": res, "radius_calibration": radii["radius_calibration"]},
        power / rest, steps=int(sim.step_count), converged=sim.step_count < max_steps,
        n_particles=int(positions.shape[0]), seconds=time.perf_counter() - t0,
        static_force_max=float(np.abs(static).max()),
        fluid_mass_change=float(sim.fluid_totals()[0] / mass0 - 1.0))


def run_all(phis: Sequence[float], box_length: float, wavelengths: Sequence[float],
            **options: Any) -> list[dict[str, Any]]:
    """Every (phi, mode, wavelength)."""
    return [measure(phi, box_length, mode, wl, **options)
            for phi in phis for mode in modes.MODES for wl in wavelengths]


def _cli(args: argparse.Namespace) -> int:
    from hcsflow.schema import check_setting

    wavelengths = modes.cli_wavelengths(args)
    check_setting("dns", "resolution", args.resolution, "--resolution")
    out = run_all(args.phi, args.box_length, wavelengths, resolution=args.resolution,
                  seed=args.seed)
    modes.print_records(out, args.json, lambda r: f", {r['seconds']:.0f} s")
    return 0


def add_validate_parser(validate: Any) -> None:
    p = validate.add_parser(
        "dns-modes", help="damping of prescribed sphere velocity modes by the resolved fluid",
        description="Spheres of a random state held in place with a shear or compaction "
        "velocity mode as moving walls; the lattice-Boltzmann fluid run to steady state; the "
        "power it takes relative to the same spheres in fluid at rest (Beetstra), beside the "
        "two-fluid continuum value (hcsflow.modes). One JSON list of records with --json.")
    modes.add_cli_arguments(p)
    p.add_argument("--resolution", type=int, default=RESOLUTION, help="nodes per d")
    p.set_defaults(func=_cli)
