"""Validation of the DNS: drag of a simple cubic (SC) array and of random arrays, and momentum
conservation.

Drag of a fixed SC array (``dns-drag``). One sphere of input radius ``a = resolution/2`` sits at
the centre of a periodic cube of ``L`` nodes; a uniform body force density ``g`` drives the
fluid nodes. At steady state the momentum-exchange force on the sphere balances the force on the
fluid, ``F_me = N_fluid g`` (checked). The body force stands for a mean pressure gradient
``-grad p = g``, and the drag per sphere of a periodic array driven by a mean pressure gradient is
``F = g L^3`` (Hasimoto 1959; the share ``g V_sphere`` acts on the sphere through the linear part
of the pressure, which the periodic lattice pressure does not carry). So

    K = g L^3 / (6 pi mu a_h U),   U = (1/L^3) sum_fluid rho u / rho_mean,

with ``U`` the superficial velocity (the velocity averaged over the whole cell, the sphere
counting as zero) — the same as a sphere moving at ``U`` through fluid of zero mean momentum.
``K`` is compared with Zick & Homsy (1982, J. Fluid Mech. 115, 13-26, Table 2, SC arrays) at the
solids fraction ``phi_h = 4 pi a_h^3/(3 L^3)``, and with Hasimoto's (1959) dilute series
``K = 1/(1 - 1.7601 c^(1/3) + c - 1.5593 c^2)``.

Hydrodynamic radius, calibrated as Ladd (1994, J. Fluid Mech. 271, 311) does: bounce-back
places the no-slip surface about half-way along the boundary links, so the sphere acts as one of
a slightly different radius ``a_h``. We measure the drag on the same sphere in a dilute array
(``L = 3 d``, ``c ~ 0.02``, where Hasimoto's series is accurate to ~1e-4) and solve
``F/(6 pi mu a_h U) = K_Hasimoto(4 pi a_h^3/(3 L^3))`` for ``a_h``; that ``a_h`` then defines
``phi_h`` and the normalisation of ``K`` at every other solids fraction at that resolution.
The calibration is done at the viscosity of the run (nu = 1/6 by default; only that is measured).

Settling sphere (``dns-settling``): the same periodic cell, but the sphere is free and moves
through the lattice, driven by a constant force ``F_ext`` along an oblique direction, while the
fluid nodes carry the opposite force ``-F_ext/N_fluid`` (updated every step, as ``N_fluid``
changes with the sphere's sub-grid position), so that no net force acts. This is the
sedimentation of a simple cubic array (the body force stands for the back-flow pressure
gradient); in the sphere's frame it is the fixed array driven by ``g = F_ext/N_fluid``. With
the slip ``W = (N_fluid/L^3) (V - <u>_fluid)`` (the superficial velocity in the sphere's frame,
``<u>_fluid`` with Guo's half-force) averaged over a window in which the sphere crosses several
nodes, ``K = <g> L^3/(6 pi mu a_h W)`` is compared with Zick & Homsy and with the fixed sphere
in the same cell. It tests what the fixed array does not: bounce-back on a moving surface,
refill and covering, the Galilean correction and the sphere's equation of motion.

Drag of a fixed random array (``dns-random-drag``): the mean drag law the CFD-DEM and the
KT-TFM use, Beetstra, van der Hoef & Kuipers (2007), is a fit to lattice-Boltzmann drag of
fixed random arrays of spheres; this check measures that drag again with this DNS, so the law as
coded (:func:`hcsflow.kinetic.hcst.beetstra_drag`) is held against a computation that shares
none of its code. ``N`` spheres are placed by random sequential addition
(:func:`hcsflow.placement.random_state`, the placement of every method) in a periodic cube of
``n = round(box_length resolution)`` nodes, with the calibrated input radius whose hydrodynamic
radius is ``d/2`` (:mod:`.radius`), and held fixed; the body force ``g`` along x drives the
fluid. With the superficial velocity ``U`` as above, the force per sphere ``g n^3/N`` is the
total fluid force (drag plus the mean-pressure-gradient share), ``K = g n^3/(6 pi mu a_h U N)``,
and Beetstra's dimensionless drag, defined without that share (force per sphere
``3 pi mu d (1-phi) F (u_g - v)``, so ``F = F_total (1-phi)/(3 pi mu d U)``), is
``F_DNS = (1 - phi) K`` at ``Re = rho_f d U/mu``. Stokes flow runs at ``nu = 1/6``, ``U ~ 1e-4``;
``Re > 0`` at a lattice velocity ``U ~ 0.02`` and ``nu = U d/Re``.

Momentum (``dns-momentum``): fluid plus sphere momentum over a run with moving, colliding,
lubricated spheres.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from hcsflow.backends.dns import lattice
from hcsflow.backends.dns.radius import hydrodynamic_radius, run_radii
from hcsflow.backends.dns.solver import Simulation
from hcsflow.backends.dns.stokes import (
    fixed_array_drag,
    fixed_sphere_drag,
    hasimoto_k,
    zick_homsy_k,
)
from hcsflow.kinetic.hcst import beetstra_drag
from hcsflow.placement import random_state

RANDOM_ARRAY_SLIP = 0.02
"""Aimed-at superficial velocity (lattice units) of a random-array run at ``Re > 0``."""
NU_MIN = 0.005
"""Smallest lattice viscosity a random-array run at ``Re > 0`` accepts (``tau_+ = 0.515``)."""


def calibrate_radius(
    resolution: int, nu: float = 1.0 / 6.0, magic: float = lattice.DEFAULT_MAGIC,
    dtype: str = "float64", device: str = "cpu", tol: float = 1e-5, max_steps: int = 40000,
    boundary: str = "bounce_back",
) -> dict[str, Any]:
    """Hydrodynamic radius ``a_h`` (lattice units) of a sphere of input radius ``resolution/2``.

    Solves ``F/(6 pi mu a_h U) = K_Hasimoto(4 pi a_h^3/(3 L^3))`` in a cell of
    ``L = round(3 resolution)`` nodes, the sphere at the position of
    :func:`.stokes.fixed_sphere_drag` (:func:`.radius.hydrodynamic_radius`, memoised).
    Returns ``a_h`` with the raw drag run.
    """
    return dict(hydrodynamic_radius(int(resolution), 0.5 * int(resolution), (0.25, 0.25, 0.25),
                                    nu=float(nu), magic=float(magic), dtype=dtype,
                                    device=device, tol=float(tol), max_steps=int(max_steps),
                                    boundary=boundary))


def _check_resolution(resolution: int) -> None:
    """ValueError naming ``resolution`` unless it is an integer in [4, 32] (nodes per d)."""
    if not isinstance(resolution, (int, np.integer)) or not 4 <= resolution <= 32:
        raise ValueError(f"resolution = {resolution!r} must be an integer in [4, 32]")


def _check_lattice(nu: float, magic: float) -> None:
    """ValueError naming ``nu`` or ``magic`` unless both are finite and > 0."""
    for name, value in (("nu", nu), ("magic", magic)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} = {value!r} must be a finite number > 0")


def drag_validation(
    phi: float, resolution: int = 10, *, nu: float = 1.0 / 6.0,
    magic: float = lattice.DEFAULT_MAGIC, dtype: str = "float64", device: str = "cpu",
    tol: float = 1e-5, max_steps: int = 40000, boundary: str = "bounce_back",
) -> dict[str, Any]:
    """``K`` of an SC array near solids fraction ``phi`` against Zick & Homsy (see module doc).

    ``boundary``: ``bounce_back`` or ``psm`` (:mod:`.psm`); the hydrodynamic radius of the
    input radius ``d/2`` calibrated as above, for ``psm`` at the run's ``nu`` (its surface
    moves with ``tau_+``, :func:`.radius.psm_input_radius`).

    The cell side is ``L = round(resolution (pi/(6 phi))^(1/3))`` nodes; the realised
    ``phi_h`` (from the calibrated ``a_h``) is what ``K`` is compared at.
    """
    if not 0.0 < phi < 0.5:
        raise ValueError(f"phi = {phi!r} must be in (0, 0.5)")
    _check_resolution(resolution)
    _check_lattice(nu, magic)
    t0 = time.perf_counter()
    # at this nu: bounce-back's surface does not move with tau (magic 3/16), the PSM's does
    cal = calibrate_radius(resolution, nu, magic, dtype, device, tol, max_steps, boundary)
    a_h = cal["a_h"]
    n = int(round(resolution * (math.pi / (6.0 * phi)) ** (1.0 / 3.0)))
    if n <= resolution + 1:
        raise ValueError(f"phi = {phi!r} gives a cell of {n} nodes, too small for resolution "
                         f"{resolution}")
    run = fixed_sphere_drag(n, 0.5 * resolution, nu, magic, dtype, device, tol, max_steps,
                            boundary=boundary)
    phi_h = 4.0 * math.pi * a_h**3 / (3.0 * n**3)
    k = run["force"] / (6.0 * math.pi * run["mu"] * a_h * run["superficial_velocity"])
    k_zh = zick_homsy_k(phi_h)
    tau_plus = lattice.tau_from_viscosity(nu)
    return {
        "check": "dns-drag",
        "phi_requested": phi,
        "phi": phi_h,
        "phi_input_radius": math.pi * resolution**3 / (6.0 * n**3),
        "resolution": resolution,
        "box_nodes": n,
        "a_input": 0.5 * resolution,
        "a_h": a_h,
        "K": k,
        "K_zick_homsy": k_zh,
        "rel_error": k / k_zh - 1.0,
        "K_hasimoto": hasimoto_k(phi_h) if phi_h < 0.2 else None,
        "nu": nu,
        "tau_plus": tau_plus,
        "tau_minus": 0.5 + magic / (tau_plus - 0.5),
        "magic": magic,
        "reynolds": run["reynolds"],
        "mach": run["superficial_velocity"] * math.sqrt(3.0),
        "force_balance_rel": run["force_me"] / run["force_balance"] - 1.0,
        "steps": run["steps"],
        "converged": bool(run["converged"] and cal["run"]["converged"]),
        "calibration": {"box_nodes": cal["n"], "steps": cal["run"]["steps"],
                        "K_input_radius": cal["run"]["force"] / (
                            6.0 * math.pi * cal["run"]["mu"] * 0.5 * resolution
                            * cal["run"]["superficial_velocity"])},
        "boundary": boundary,
        "dtype": dtype,
        "device": device,
        "seconds": time.perf_counter() - t0,
    }


def momentum_check(
    n_steps: int = 200, *, galilean: bool = False, dtype: str = "float64", device: str = "cpu",
    boundary: str = "bounce_back",
) -> dict[str, Any]:
    """Fluid plus sphere momentum before and after ``n_steps`` with moving, colliding spheres.

    Three spheres (radius 3, density 10) in a 16 x 18 x 20 box, two of them on a collision
    course, restitution 0.8 and lubrication on; the fluid starts at rest.
    """
    if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 1:
        raise ValueError(f"steps = {n_steps!r} must be an integer >= 1")
    positions = np.array([[4.0, 4.5, 5.0], [11.2, 5.1, 6.0], [7.5, 12.5, 14.0]])
    velocities = np.array([[0.05, 0.004, 0.01], [-0.05, 0.0, -0.004], [0.01, -0.02, 0.03]])
    mass = 10.0 * 4.0 / 3.0 * math.pi * 27.0
    sim = Simulation((16, 18, 20), positions, velocities, radius=3.0, nu=0.05, mass=mass,
                     inertia=0.4 * mass * 9.0, restitution=0.8, lub_cutoff=0.5,
                     lub_epsilon=0.05, galilean=galilean, dtype=dtype, device=device,
                     boundary=boundary)
    p0 = sim.total_momentum()
    sim.run(n_steps)
    p1 = sim.total_momentum()
    return {"check": "dns-momentum", "p_initial": p0.tolist(), "p_final": p1.tolist(),
            "abs_error": float(np.abs(p1 - p0).max()),
            "scale": float(mass * np.abs(velocities).sum()), "collisions": sim.n_collisions,
            "galilean_correction": galilean, "dtype": dtype, "device": device,
            "boundary": boundary}


def settling_validation(
    phi: float, resolution: int = 10, *, nu: float = 1.0 / 6.0,
    magic: float = lattice.DEFAULT_MAGIC, density_ratio: float = 4.0, slip: float = 1e-3,
    galilean: bool = True, dtype: str = "float64", device: str = "cpu",
    relax_nodes: float = 3.0, window_nodes: float = 6.0, boundary: str = "bounce_back",
) -> dict[str, Any]:
    """``K`` of a settling simple cubic array near ``phi`` (see the module doc).

    ``boundary``: as :func:`drag_validation`'s. With ``psm`` the fluid is the share
    ``V_f = sum (1 - B)`` of the nodes (the body force acts on it), every node holds fluid, and
    the fluid's mean velocity is that of the momentum outside the sphere,
    ``(J - rho_mean V_s V)/(rho_mean V_f)``, ``V_s = n^3 - V_f`` (the fluid inside moves with the
    sphere).

    ``density_ratio`` is ``rho_s/rho_f`` of the sphere; ``slip`` the aimed-at slip velocity
    (lattice units; ``Re = slip d/nu``, 0.06 by default). The sphere first travels
    ``relax_nodes`` lattice spacings (transient), then ``window_nodes`` over which the force
    and slip are averaged; ``K`` of each half of the window is reported as ``K_halves``.
    """
    if not 0.0 < phi < 0.5:
        raise ValueError(f"phi = {phi!r} must be in (0, 0.5)")
    _check_resolution(resolution)
    if not density_ratio > 1.0:
        raise ValueError(f"density_ratio = {density_ratio!r} must be > 1")
    if not 0.0 < slip <= 0.01:
        raise ValueError(f"slip = {slip!r} must be in (0, 0.01] (lattice units)")
    _check_lattice(nu, magic)
    t0 = time.perf_counter()
    a_h = calibrate_radius(resolution, nu, magic, dtype, device, boundary=boundary)["a_h"]
    n = int(round(resolution * (math.pi / (6.0 * phi)) ** (1.0 / 3.0)))
    if n <= resolution + 1:
        raise ValueError(f"phi = {phi!r} gives a cell of {n} nodes, too small for resolution "
                         f"{resolution}")
    radius = 0.5 * resolution
    phi_h = 4.0 * math.pi * a_h**3 / (3.0 * n**3)
    k_guess = zick_homsy_k(phi_h)
    direction = np.array([1.0, 0.6, 0.3])
    direction /= np.linalg.norm(direction)
    mass = density_ratio * 4.0 / 3.0 * math.pi * radius**3
    mu = nu  # rho_f = 1
    centre = np.full((1, 3), 0.5 * (n - 1) + 0.25)
    sim = Simulation((n, n, n), centre, np.zeros((1, 3)), radius=radius, nu=nu, magic=magic,
                     mass=mass, inertia=0.4 * mass * radius**2, galilean=galilean,
                     dtype=dtype, device=device, boundary=boundary)
    n_fluid0 = sim.fluid_volume
    f_ext = 6.0 * math.pi * mu * a_h * slip * k_guess * n_fluid0 / n**3
    sim.particle_force = (f_ext * direction).reshape(1, 3)
    relax_steps = int(math.ceil(relax_nodes / slip))
    window_steps = 2 * int(math.ceil(0.5 * window_nodes / slip))
    sample_every = 10
    g_series: list[float] = []
    w_series: list[float] = []
    travelled = np.zeros(3)
    n_fluid = n_fluid0
    for step in range(relax_steps + window_steps):
        g = f_ext / n_fluid
        sim.fluid_force = tuple(float(c) for c in -g * direction)
        sim.step()
        travelled += sim.velocities[0]
        n_fluid = sim.fluid_volume  # after the sphere has moved
        if step >= relax_steps and (step - relax_steps) % sample_every == 0:
            mass_f, j = sim.fluid_totals()
            j = j + 0.5 * g * direction * n_fluid
            if boundary == "psm":
                rho_mean = mass_f / n**3
                u_fluid = ((j - rho_mean * (n**3 - n_fluid) * sim.velocities[0])
                           / (rho_mean * n_fluid))
            else:
                u_fluid = j / mass_f
            w_series.append(float((sim.velocities[0] - u_fluid) @ direction) * n_fluid / n**3)
            g_series.append(g)
    g_arr = np.asarray(g_series)
    w_arr = np.asarray(w_series)
    norm = 6.0 * math.pi * mu * a_h / n**3

    def k_of(sl: slice) -> float:
        return float(g_arr[sl].mean() / (norm * w_arr[sl].mean()))

    half = len(w_arr) // 2
    k = k_of(slice(None))
    fixed = fixed_sphere_drag(n, radius, nu, magic, dtype, device, 1e-5, 40000,
                              boundary=boundary)
    k_fixed = fixed["force"] / (6.0 * math.pi * fixed["mu"] * a_h
                                * fixed["superficial_velocity"])
    k_zh = zick_homsy_k(phi_h)
    return {
        "check": "dns-settling",
        "phi_requested": phi,
        "phi": phi_h,
        "resolution": resolution,
        "box_nodes": n,
        "a_h": a_h,
        "K": k,
        "K_halves": [k_of(slice(0, half)), k_of(slice(half, None))],
        "K_fixed": k_fixed,
        "K_zick_homsy": k_zh,
        "rel_error": k / k_zh - 1.0,
        "rel_to_fixed": k / k_fixed - 1.0,
        "slip": float(w_arr.mean()),
        "slip_fluctuation": float(w_arr.std() / abs(w_arr.mean())),
        "reynolds": float(w_arr.mean()) * 2.0 * radius / nu,
        "nodes_travelled": float(np.linalg.norm(travelled)),
        "density_ratio": density_ratio,
        "galilean_correction": galilean,
        "nu": nu,
        "magic": magic,
        "steps": sim.step_count,
        "dtype": dtype,
        "device": device,
        "boundary": boundary,
        "seconds": time.perf_counter() - t0,
    }


def random_array_validation(
    phi: float, box_length: float, resolution: int = 10, *, seeds: tuple[int, ...] = (1,),
    reynolds: float = 0.0, magic: float = lattice.DEFAULT_MAGIC, dtype: str = "float64",
    device: str = "cpu", tol: float = 1e-5, max_steps: int = 200000,
) -> dict[str, Any]:
    """Beetstra's ``F(phi, Re)`` against the DNS drag of fixed random arrays (module doc).

    ``phi`` in (0, 0.35] (random sequential addition), ``box_length`` the cube side in ``d``,
    ``resolution`` nodes per ``d`` (one with a committed radius calibration), one run per seed
    of ``seeds``; ``reynolds`` the aimed-at ``Re = rho_f d U/mu`` (0: Stokes flow), each run
    compared at its realised ``phi`` and ``Re``. Returns the runs and the mean of
    ``F_DNS/F_Beetstra`` over them.
    """
    if not 0.0 < phi <= 0.35:
        raise ValueError(f"phi = {phi!r} must be in (0, 0.35] (random sequential addition)")
    if not math.isfinite(box_length) or box_length < 2.0:
        raise ValueError(f"box_length = {box_length!r} must be >= 2 (diameters)")
    _check_resolution(resolution)
    re_max = RANDOM_ARRAY_SLIP * resolution / NU_MIN
    if not (math.isfinite(reynolds) and 0.0 <= reynolds <= re_max):
        raise ValueError(f"reynolds = {reynolds!r} must be in [0, {re_max:g}] at resolution "
                         f"{resolution} (nu >= {NU_MIN} at a lattice velocity "
                         f"{RANDOM_ARRAY_SLIP})")
    if not seeds:
        raise ValueError("seeds must name at least one seed")
    radii = run_radii(int(resolution))
    a_in = radii["input_radius"] * resolution
    a_h = radii["hydrodynamic_radius"] * resolution
    n = int(round(box_length * resolution))
    u_target = RANDOM_ARRAY_SLIP if reynolds > 0.0 else 1e-4
    nu = u_target * 2.0 * a_h / reynolds if reynolds > 0.0 else 1.0 / 6.0
    _check_lattice(nu, magic)
    t0 = time.perf_counter()
    runs = []
    for seed in seeds:
        positions, _ = random_state(phi, n / resolution, int(seed))
        n_spheres = len(positions)
        phi_h = n_spheres * 4.0 * math.pi * a_h**3 / (3.0 * n**3)
        # the body force that gives about u_target if the law holds
        k_guess = beetstra_drag(phi_h, reynolds) / (1.0 - phi_h)
        g = 6.0 * math.pi * nu * a_h * u_target * k_guess * n_spheres / (n**3 * (1.0 - phi_h))
        run = fixed_array_drag(positions * resolution, n, a_in, g, nu, magic, dtype, device,
                               tol, max_steps)
        u_s = run["superficial_velocity"]
        k = run["force"] / (6.0 * math.pi * run["mu"] * a_h * u_s * n_spheres)
        re_h = u_s * 2.0 * a_h / nu
        f_dns = (1.0 - phi_h) * k
        f_law = beetstra_drag(phi_h, re_h)
        runs.append({
            "seed": int(seed), "n_spheres": n_spheres, "phi": phi_h, "reynolds": re_h,
            "K": k, "F_dns": f_dns, "F_beetstra": f_law, "ratio": f_dns / f_law,
            "steps": run["steps"],
            "converged": bool(run["converged"]),
            "force_balance_rel": run["force_me"] / run["force_balance"] - 1.0,
            "mach": u_s * math.sqrt(3.0), "seconds": run["seconds"],
        })
    ratios = np.array([r["ratio"] for r in runs])
    return {
        "check": "dns-random-drag",
        "phi_requested": phi,
        "reynolds_requested": reynolds,
        "box_length": n / resolution,
        "box_nodes": n,
        "resolution": resolution,
        "a_input": a_in,
        "a_h": a_h,
        "nu": nu,
        "magic": magic,
        "runs": runs,
        "ratio_mean": float(ratios.mean()),
        "ratio_spread": float(ratios.max() - ratios.min()),
        "converged": all(r["converged"] for r in runs),
        "dtype": dtype,
        "device": device,
        "seconds": time.perf_counter() - t0,
    }
