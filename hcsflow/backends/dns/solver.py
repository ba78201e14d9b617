"""Time stepping of the particle-resolved DNS: fluid (TRT lattice Boltzmann) plus moving spheres.

Units and scales (the case is fixed by ``phi, e, Re_T0, rho*, L*``; see the physics reference):

* Length: ``d = resolution`` lattice units (diameter; spheres collide at distance ``d``, the
  solid map has the input radius of :mod:`.radius`, whose hydrodynamic radius is ``d/2``);
  grid side ``n = L* d`` nodes (must be an integer).
* Velocity: ``sqrt(T0) = u0`` lattice units (``velocity_scale``, default 0.03). The particle Mach
  number ``Ma = sqrt(3 T0)/c_s = 3 u0`` (0.09 by default) stays below 0.1.
* Time: one step is ``dt* = u0/d``; ``u0`` is adjusted down (by < 1 step in ``d/u0``) so that an
  output interval is a whole number of steps.
* Fluid: ``rho_f = 1``, ``nu = u0 d/Re_T0`` (``mu_f = rho_f d sqrt(T0)/Re_T0``), ``tau_+ = 3 nu +
  1/2``; TRT ``tau_-`` from the magic parameter. ``tau_+`` must exceed 1/2; the range
  (0.51, 2) is what we call stable and is reported (:data:`.lattice.TAU_STABLE`).
* Spheres: ``rho_s = rho* rho_f``, mass ``m = rho_s pi d^3/6``, moment of inertia ``m d^2/10``.

One time step (one array holds the post-collision populations, in one of the two layouts of
:mod:`.layout`, which alternate from step to step; host copies are canonical):

1. links of every sphere from the current solid map; bounce-back writes ghost slots and gives
   the hydrodynamic force and torque (:mod:`.bounce_back`);
2. fused pull-stream + TRT collision of the fluid nodes, in place (on the CPU 1 and 2 are one
   sweep, plane by plane, :mod:`.coupled_sweep`; on CUDA two kernels);
3. sphere velocities ``V += (F_hyd + F_lub + F_ext)/m``, spins ``Omega += T/I``;
4. ballistic motion over the step with hard-sphere collisions (restitution ``e``);
5. the solid map follows the spheres: uncovered nodes are refilled, covered nodes hand over
   their momentum (both go to the sphere's velocity at once);
6. every ``drift_every`` steps (if set), drift removal (the paper's flux renormalisation): the
   mean sphere velocity is subtracted from the spheres, and the mean fluid velocity
   ``J_fluid/M_fluid`` from the fluid nodes (:func:`.kernels_cpu.shift_velocity`); what is
   removed is added to :attr:`Simulation.removed_momentum` and logged in
   :attr:`Simulation.drift_log`.

Without the Galilean correction, fluid plus sphere momentum plus the momentum removed is
conserved to round-off.

With ``boundary="psm"`` (CPU only) steps 1-2 are the partially saturated method instead
(:mod:`.psm`): every node holds fluid, the spheres enter the sweep as a solid fraction per node
and the hydrodynamic force is what the solid collision takes from the fluid; step 5 recomputes
the solid fractions from the new positions (nothing is refilled or handed over). Fluid plus
sphere momentum is conserved to round-off there too.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from hcsflow.backends.dns import contacts, covering, lattice, layout, solid_map

DEFAULT_VELOCITY_SCALE = 0.03
"""Default ``sqrt(T0)`` in lattice units (particle Mach number ``3 u0 = 0.09``)."""
DEFAULT_LUB_CUTOFF = 0.5
"""Default gap below which lubrication is added, lattice units (the paper: about half a node)."""
DEFAULT_EPSILON = 0.01
"""Default roughness cut-off of the lubrication singularity, in units of ``d``."""
BOUNDARIES = ("bounce_back", "psm")
"""How the spheres meet the fluid: link bounce-back (:mod:`.coupled_sweep`, the default) or the
partially saturated method (:mod:`.psm`, CPU only)."""


@dataclass(frozen=True)
class DNSUnits:
    """The lattice scales of one case (all lattice units unless named otherwise)."""

    resolution: int
    n: int
    velocity_scale: float
    steps_per_output: int
    nu: float
    tau_plus: float
    tau_minus: float
    magic: float
    mach_particle: float
    rho_s: float
    mass: float
    inertia: float
    radius: float
    lub_cutoff: float
    epsilon: float

    @property
    def dt_star(self) -> float:
        """``t*`` per step, ``u0/d``."""
        return self.velocity_scale / self.resolution

    @property
    def tau_in_stable_range(self) -> bool:
        lo, hi = lattice.TAU_STABLE
        return lo <= self.tau_plus <= hi

    def as_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["dt_star"] = self.dt_star
        out["tau_in_stable_range"] = self.tau_in_stable_range
        return out


def _positive(name: str, value: float) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name} = {value!r} must be a finite number > 0")
    return v


def dns_units(
    resolution: int,
    box_length: float,
    re_t0: float,
    rho_star: float = 1000.0,
    *,
    velocity_scale: float = DEFAULT_VELOCITY_SCALE,
    magic: float = lattice.DEFAULT_MAGIC,
    output_interval: float = 1.0,
    lub_cutoff: float = DEFAULT_LUB_CUTOFF,
    epsilon: float = DEFAULT_EPSILON,
) -> DNSUnits:
    """Lattice scales of a case; ValueError naming any argument out of range.

    ``resolution`` in [4, 64] nodes per diameter; ``box_length * resolution`` must be an
    integer; ``velocity_scale`` in (0, 0.1/3] (so ``Ma = 3 u0 <= 0.1``); ``tau_+ > 1/2 + 1e-3``.
    """
    if not isinstance(resolution, (int, np.integer)) or not 4 <= int(resolution) <= 64:
        raise ValueError(f"resolution = {resolution!r} must be an integer in [4, 64]")
    resolution = int(resolution)
    box_length = _positive("box_length", box_length)
    n_float = box_length * resolution
    n = int(round(n_float))
    if abs(n - n_float) > 1e-9 or n < 2 * resolution:
        raise ValueError(
            f"box_length * resolution = {n_float:g} must be an integer >= 2 resolution "
            f"(box_length = {box_length:g}, resolution = {resolution})"
        )
    re_t0 = _positive("re_t0", re_t0)
    rho_star = _positive("rho_star", rho_star)
    u0 = _positive("velocity_scale", velocity_scale)
    if u0 > 0.1 / 3.0 + 1e-12:
        raise ValueError(
            f"velocity_scale = {velocity_scale!r} must be in (0, {0.1 / 3:.4g}] so that the "
            "particle Mach number sqrt(3 T0)/c_s = 3 velocity_scale stays <= 0.1"
        )
    output_interval = _positive("output_interval", output_interval)
    steps = int(math.ceil(output_interval * resolution / u0 - 1e-9))
    if steps < 1:
        raise ValueError(f"output_interval = {output_interval!r} is shorter than one lattice step "
                         f"(velocity_scale / resolution = {u0 / resolution:.3g} in t*)")
    u0 = output_interval * resolution / steps
    nu = u0 * resolution / re_t0
    tau_plus = lattice.tau_from_viscosity(nu)
    if tau_plus < lattice.TAU_MIN:
        raise ValueError(
            f"tau_+ = {tau_plus:.5g} (nu = {nu:.3g}) is below {lattice.TAU_MIN}: raise "
            f"velocity_scale or resolution, or lower re_t0 = {re_t0:g}"
        )
    magic = _positive("magic", magic)
    tau_minus = 0.5 + magic / (tau_plus - 0.5)
    radius = 0.5 * resolution
    rho_s = rho_star
    mass = rho_s * math.pi * resolution**3 / 6.0
    return DNSUnits(
        resolution=resolution, n=n, velocity_scale=u0, steps_per_output=steps, nu=nu,
        tau_plus=tau_plus, tau_minus=tau_minus, magic=magic, mach_particle=3.0 * u0,
        rho_s=rho_s, mass=mass, inertia=0.4 * mass * radius**2, radius=radius,
        lub_cutoff=_positive("lub_cutoff", lub_cutoff), epsilon=_positive("epsilon", epsilon),
    )


def _is_populations(arr: np.ndarray) -> bool:
    """``arr`` is a population array ``f[q, x, y, z]`` (which the CPU stores padded)."""
    return arr.ndim == 4 and arr.shape[0] == 19


class CpuOps:
    """The lattice operations of :class:`Simulation` on the CPU (numba kernels)."""

    name = "cpu"

    def to_device(self, arr: np.ndarray) -> np.ndarray:
        """A copy of ``arr``; population arrays (19, nx, ny, nz) padded (:func:`.padded_like`)."""
        if _is_populations(arr):
            out = self.empty_like(arr)
            out[...] = arr
            return out
        return np.ascontiguousarray(arr).copy()

    def to_host(self, arr: np.ndarray) -> np.ndarray:
        return np.array(arr, copy=True, order="C")

    def empty_like(self, arr: np.ndarray) -> np.ndarray:
        if _is_populations(arr):
            from hcsflow.backends.dns import kernels_cpu

            return kernels_cpu.padded_like(arr)
        return np.empty_like(arr)

    def fill_equilibrium(self, f: np.ndarray, rho: float, u: tuple[float, float, float]) -> None:
        from hcsflow.backends.dns import kernels_cpu

        kernels_cpu.fill_equilibrium(f, rho, u[0], u[1], u[2])

    def stream_collide(self, f, lam_e, lam_o, pushed: bool, solid=None, force=None) -> None:
        """One step of ``f`` in place from the layout ``pushed`` (:mod:`.layout`)."""
        from hcsflow.backends.dns import kernels_cpu

        kernels_cpu.stream_collide(f, lam_e, lam_o, pushed, solid=solid, force=force)

    def coupled_stream_collide(self, f, lam_e, lam_o, pushed: bool, solid, owner, positions,
                               velocities, omegas, galilean: float, radius: float, acc,
                               force=None):
        """Bounce-back on every link and one step of ``f``; the force and torque on each
        sphere (:func:`.coupled_sweep.coupled_stream_collide`)."""
        from hcsflow.backends.dns import coupled_sweep

        return coupled_sweep.coupled_stream_collide(f, lam_e, lam_o, pushed, solid, owner,
                                                    positions, velocities, omegas, galilean,
                                                    radius, acc, force)

    def update_solid(self, solid, uncovered, covered) -> None:
        """Nothing to do: :func:`.solid_map.update_owner` updated the host mask, which is this."""

    def refill(self, f, solid, nodes_p, u_nodes, pushed: bool) -> np.ndarray:
        out = np.zeros((nodes_p.shape[0], 3))
        if nodes_p.shape[0]:
            covering.refill(f, solid, nodes_p, u_nodes, pushed, out)
        return out

    def node_momentum(self, f, nodes_p, pushed: bool) -> np.ndarray:
        out = np.zeros((nodes_p.shape[0], 3))
        if nodes_p.shape[0]:
            covering.node_momentum(f, nodes_p, pushed, out)
        return out

    def shift_velocity(self, f, solid, du: np.ndarray, pushed: bool) -> None:
        from hcsflow.backends.dns import kernels_cpu

        kernels_cpu.shift_velocity(f, solid, float(du[0]), float(du[1]), float(du[2]), pushed)

    def synchronize(self) -> None:
        """CPU kernels are synchronous."""


def make_ops(device: str) -> Any:
    """The operations object of ``device`` (``cpu`` or ``cuda``)."""
    if device == "cpu":
        return CpuOps()
    if device == "cuda":
        from hcsflow.backends.dns.kernels_cuda import CudaOps

        return CudaOps()
    raise ValueError(f"device = {device!r} must be one of ['cpu', 'cuda']")


def _check_dtype(dtype: str) -> np.dtype:
    if dtype not in ("float64", "float32"):
        raise ValueError(f"dtype = {dtype!r} must be one of ['float64', 'float32']")
    return np.dtype(dtype)


class _Mirrored:
    """An attribute of :class:`Simulation` that lives on the device on the CUDA path.

    On the CPU it is a plain attribute (the array itself, changed in place by the kernels). On
    CUDA (:class:`.particles_cuda.DeviceParticles`) reading it copies the device array to the
    host and setting it uploads the value: a read is a copy, so change it by assignment
    (``sim.velocities = v``; ``sim.velocities -= dv`` works too), not in place.
    """

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name
        self.slot = "_" + name

    def __get__(self, obj: Any, objtype: type | None = None) -> Any:
        if obj is None:
            return self
        dev = obj.__dict__.get("_dev")
        if dev is not None:
            return dev.get(self.name)
        return obj.__dict__[self.slot]

    def __set__(self, obj: Any, value: Any) -> None:
        obj.__dict__[self.slot] = value
        dev = obj.__dict__.get("_dev")
        if dev is not None:
            dev.put(self.name, value)


class Simulation:
    """Fluid on an ``(nx, ny, nz)`` periodic lattice with spheres of radius ``radius``.

    Parameters (lattice units): ``radius`` the input radius of the solid map and the links;
    ``contact_radius`` (default ``radius``) the radius at which spheres collide and from which
    the lubrication gap is measured (the hydrodynamic surface, :mod:`.radius`);
    ``positions``/``velocities``/``omegas`` (N, 3) of the spheres;
    ``nu`` and ``magic`` of the fluid; ``mass``, ``inertia`` of one sphere; ``restitution``;
    ``mu`` for lubrication (``rho_f nu``, ``rho_f = 1``); ``lub_cutoff`` (lattice units) and
    ``lub_epsilon`` (lattice units) of the lubrication force (``lub_cutoff = 0`` turns it off);
    ``galilean`` 1 or 0 for the Wen et al. force correction; ``fixed`` keeps spheres in place
    (for the drag of a fixed array); ``fluid_force`` a uniform body force density on the fluid
    nodes; ``particle_force`` an external force on every sphere (N, 3) or (3,);
    ``drift_every`` the number of steps between drift removals (0: never); ``boundary`` one of
    :data:`BOUNDARIES` (``psm``: the partially saturated method, :mod:`.psm`, CPU only).

    On ``device="cuda"`` populations, spheres, the owner map and the solid mask stay on the GPU
    and a step makes no copy between host and device (:class:`.particles_cuda.DeviceParticles`);
    the attributes below that hold them copy on reading (:class:`_Mirrored`).
    """

    positions = _Mirrored()
    velocities = _Mirrored()
    omegas = _Mirrored()
    particle_force = _Mirrored()
    hydro_force = _Mirrored()
    hydro_torque = _Mirrored()
    owner = _Mirrored()
    solid_host = _Mirrored()
    n_collisions = _Mirrored()
    removed_momentum = _Mirrored()
    drift_log = _Mirrored()

    def __init__(
        self,
        shape: tuple[int, int, int],
        positions: np.ndarray,
        velocities: np.ndarray,
        *,
        radius: float,
        nu: float,
        contact_radius: float | None = None,
        magic: float = lattice.DEFAULT_MAGIC,
        mass: float = 1.0,
        inertia: float = 1.0,
        restitution: float = 1.0,
        lub_cutoff: float = 0.0,
        lub_epsilon: float = 0.01,
        galilean: bool = True,
        fixed: bool = False,
        fluid_force: tuple[float, float, float] | None = None,
        particle_force: np.ndarray | None = None,
        omegas: np.ndarray | None = None,
        drift_every: int = 0,
        dtype: str = "float64",
        device: str = "cpu",
        boundary: str = "bounce_back",
    ) -> None:
        self.shape = tuple(int(s) for s in shape)
        if boundary not in BOUNDARIES:
            raise ValueError(f"boundary = {boundary!r} must be one of {list(BOUNDARIES)}")
        if boundary == "psm" and device != "cpu":
            raise ValueError(f"boundary = 'psm' runs on the CPU only, not device = {device!r}")
        self.boundary = boundary
        if len(self.shape) != 3 or min(self.shape) < 3:
            raise ValueError(f"shape = {shape!r} must be three integers >= 3")
        self._dev: Any = None
        self.dtype = _check_dtype(dtype)
        self.ops = make_ops(device)
        self.device = device
        self.radius = _positive("radius", radius)
        self.contact_radius = (self.radius if contact_radius is None
                               else _positive("contact_radius", contact_radius))
        self.nu = _positive("nu", nu)
        self.lam_e, self.lam_o = lattice.relaxation_rates(self.nu, magic)
        self.magic = float(magic)
        self.mass = _positive("mass", mass)
        self.inertia = _positive("inertia", inertia)
        if not 0.0 < restitution <= 1.0:
            raise ValueError(f"restitution = {restitution!r} must be in (0, 1]")
        self.restitution = float(restitution)
        self.lub_cutoff = float(lub_cutoff)
        self.lub_epsilon = float(lub_epsilon)
        self.galilean = 1.0 if galilean else 0.0
        self.fixed = bool(fixed)
        self.fluid_force = None if fluid_force is None else tuple(float(g) for g in fluid_force)
        self.box = np.array(self.shape, dtype=np.float64)
        self.positions = np.array(positions, dtype=np.float64).reshape(-1, 3) % self.box
        self.velocities = np.array(velocities, dtype=np.float64).reshape(-1, 3).copy()
        n_p = self.positions.shape[0]
        self._n_p = int(n_p)
        self.omegas = (np.zeros((n_p, 3)) if omegas is None
                       else np.array(omegas, dtype=np.float64).reshape(n_p, 3).copy())
        self.particle_force = (np.zeros((n_p, 3)) if particle_force is None
                               else np.broadcast_to(np.asarray(particle_force, float),
                                                    (n_p, 3)).copy())
        if n_p > 1:
            contacts.check_no_overlap(self.positions, 2.0 * self.contact_radius, self.box)
        self.owner = np.empty(self.shape, dtype=np.int32)
        self._b: np.ndarray | None = None
        self._map_spheres()
        f0 = np.empty((19, *self.shape), dtype=self.dtype)
        self.f = self.ops.to_device(f0)
        # every slot defined (those of solid nodes that no link writes too), so populations()
        # and checkpoints are, and equal on every device
        self.ops.fill_equilibrium(self.f, 1.0, (0.0, 0.0, 0.0))
        self.pushed = True
        """The layout :attr:`f` is in (:mod:`.layout`): pushed at the start, then alternating."""
        self.step_count = 0
        self.n_collisions = 0
        self.hydro_force = np.zeros((n_p, 3))
        self.hydro_torque = np.zeros((n_p, 3))
        self._sums: np.ndarray | None = None  # per-plane force sums of the CPU sweep
        if not isinstance(drift_every, (int, np.integer)) or drift_every < 0:
            raise ValueError(f"drift_every = {drift_every!r} must be an integer >= 0 (steps)")
        self.drift_every = int(drift_every)
        self.removed_momentum = np.zeros(3)
        self.drift_log: list[tuple[int, float, float]] = []
        """(step, |particle momentum removed|, |fluid momentum removed|) of each removal."""
        if self.ops.name == "cuda":
            from hcsflow.backends.dns.particles_cuda import DeviceParticles

            self._dev = DeviceParticles(self)

    def _map_spheres(self) -> None:
        """The owner map and solid mask from the positions (bounce-back), or the owner map and
        the weights of the solid collision (PSM, :mod:`.psm`: every node holds fluid)."""
        if self.boundary == "psm":
            from hcsflow.backends.dns import psm

            if self._b is None:  # made once; every step refills them in place
                self._b = np.zeros(self.shape)
                self._eps = np.zeros(self.shape)
                self.solid_host = np.zeros(self.shape, dtype=np.uint8)
            psm.solid_fraction(self.positions, self.radius,
                               lattice.tau_from_viscosity(self.nu), self._b, self.owner,
                               self._eps)
            return
        solid_map.mark_owner(self.owner, self.positions, self.radius)
        self.solid_host = (self.owner >= 0).astype(np.uint8)

    # --- state ----------------------------------------------------------------------------
    @property
    def fluid_volume(self) -> float:
        """Volume of fluid in node volumes: the fluid nodes (bounce-back), or ``sum (1 - B)``
        (PSM, where a body force acts on that share of each node)."""
        if self._b is not None:
            return float(self._b.size - self._b.sum())
        return float(np.count_nonzero(self.solid_host == 0))

    @property
    def fluid_nodes(self) -> int:
        """Nodes that hold fluid: the fluid nodes (bounce-back), every node (PSM)."""
        return int(np.count_nonzero(self.solid_host == 0))

    @property
    def n_particles(self) -> int:
        return self._n_p

    @property
    def solid(self) -> Any:
        """The solid mask where the kernels use it (the host array on the CPU)."""
        return self._solid_host if self._dev is None else self._dev.solid

    def populations(self) -> np.ndarray:
        """Host copy of the post-collision populations ``f[q, x, y, z]`` (canonical layout)."""
        # on the CPU straight from the array (canonical() makes the one copy)
        host = self.f if self.ops.name == "cpu" else self.ops.to_host(self.f)
        return layout.canonical(host, self.pushed)

    def fluid_totals(self) -> tuple[float, np.ndarray]:
        """Fluid mass and momentum ``sum_fluid sum_q f_q c_q`` (lattice units)."""
        from hcsflow.backends.dns import kernels_cpu

        f = self.populations()
        mass, jx, jy, jz, _ = kernels_cpu.fluid_totals(f, self.solid_host, True)
        return float(mass), np.array([jx, jy, jz])

    def total_momentum(self) -> np.ndarray:
        """Fluid plus sphere momentum (lattice units)."""
        _, j = self.fluid_totals()
        return j + self.mass * self.velocities.sum(axis=0)

    def remove_drift(self) -> tuple[np.ndarray, np.ndarray]:
        """Subtract the mean sphere velocity and the mean fluid velocity (lattice units).

        Returns the sphere and fluid momenta removed, (3,) each; both are added to
        :attr:`removed_momentum` and logged in :attr:`drift_log`. Fixed spheres keep their
        (zero) velocity; only the fluid is shifted then. On CUDA the removal runs on the device
        and returns ``(None, None)`` (the amounts are in :attr:`drift_log`).
        """
        if self._dev is not None:
            self._dev.remove_drift(self)
            return None, None
        removed_p = np.zeros(3)
        if self.n_particles and not self.fixed:
            mean_v = self.velocities.mean(axis=0)
            self.velocities -= mean_v
            removed_p = self.mass * self.n_particles * mean_v
        mass, j = self.fluid_totals()
        removed_f = j.copy()
        if mass > 0.0:
            self.ops.shift_velocity(self.f, self.solid, -j / mass, self.pushed)
        self.removed_momentum += removed_p + removed_f
        self.drift_log.append((self.step_count, float(np.linalg.norm(removed_p)),
                               float(np.linalg.norm(removed_f))))
        return removed_p, removed_f

    def granular_temperature(self) -> float:
        """``T = (1/3N) sum |V_i - <V>|^2`` (lattice units)."""
        dv = self.velocities - self.velocities.mean(axis=0)
        return float((dv * dv).sum() / (3.0 * max(self.n_particles, 1)))

    # --- one step -------------------------------------------------------------------------
    def _fluid_mask(self) -> Any:
        """The solid mask for the fluid step: None (every node fluid, the plain kernel) without
        spheres and force; the forced kernel always takes the mask, so it gets it then too,
        rather than a mask of zeros made for every step."""
        return self.solid if self.n_particles or self.fluid_force is not None else None

    def step(self) -> None:
        """Advance fluid and spheres by one lattice time step (see the module docstring)."""
        self._advance()
        if self.drift_every and self.step_count % self.drift_every == 0:
            self.remove_drift()

    def _advance(self) -> None:
        ops = self.ops
        n_p = self.n_particles
        if self._dev is not None:  # everything on the GPU, no copies
            if n_p:
                self._dev.links(self)
            ops.stream_collide(self.f, self.lam_e, self.lam_o, self.pushed,
                               solid=self._fluid_mask(), force=self.fluid_force)
            self.pushed = not self.pushed
            self.step_count += 1
            if n_p and not self.fixed:
                self._dev.move(self)
            return
        if n_p and self._sums is None:
            from hcsflow.backends.dns.coupled_sweep import sphere_sums

            self._sums = sphere_sums(n_p, self.radius)
        if n_p and self._b is not None:
            from hcsflow.backends.dns import psm

            self.hydro_force, self.hydro_torque = psm.psm_stream_collide(
                self.f, self.lam_e, self.lam_o, self.pushed, self._b, self.owner,
                self.positions, self.velocities, self.omegas, self.radius, self._sums,
                self.fluid_force)
        elif n_p:
            self.hydro_force, self.hydro_torque = ops.coupled_stream_collide(
                self.f, self.lam_e, self.lam_o, self.pushed, self.solid, self.owner,
                self.positions, self.velocities, self.omegas, self.galilean, self.radius,
                self._sums, self.fluid_force)
        else:
            ops.stream_collide(self.f, self.lam_e, self.lam_o, self.pushed,
                               solid=self._fluid_mask(), force=self.fluid_force)
        self.pushed = not self.pushed
        self.step_count += 1
        if not n_p or self.fixed:
            return
        force = self.hydro_force + self.particle_force
        if self.lub_cutoff > 0.0:
            force = force + contacts.lubrication_forces(
                self.positions, self.velocities, self.contact_radius, self.nu, self.lub_cutoff,
                self.lub_epsilon, self.box)
        self.velocities += force / self.mass
        self.omegas += self.hydro_torque / self.inertia
        self.n_collisions += contacts.advance_collisions(
            self.positions, self.velocities, 1.0, 2.0 * self.contact_radius, self.restitution,
            self.box)
        if self._b is not None:  # PSM: the weights follow the spheres, nothing to refill
            self._map_spheres()
            return
        uncovered, covered = solid_map.update_owner(
            self.owner, self.solid_host, self.positions, self.radius)
        ops.update_solid(self.solid, uncovered, covered)
        impulse = np.zeros((n_p, 3))
        if uncovered.shape[0]:
            u_nodes = covering.surface_velocity(self.positions, self.velocities, self.omegas,
                                                 uncovered, self.shape)
            given = ops.refill(self.f, self.solid, uncovered, u_nodes, self.pushed)
            np.add.at(impulse, uncovered[:, 3], -given)
        if covered.shape[0]:
            taken = ops.node_momentum(self.f, covered, self.pushed)
            np.add.at(impulse, covered[:, 3], taken)
        self.velocities += impulse / self.mass

    def run(self, n_steps: int) -> None:
        """``n_steps`` calls of :meth:`step`."""
        for _ in range(int(n_steps)):
            self.step()

    # --- checkpoints ----------------------------------------------------------------------
    def state(self) -> dict[str, np.ndarray]:
        """Everything needed to continue the run bit for bit (host arrays)."""
        return {
            "f": self.populations(), "positions": self.positions.copy(),
            "velocities": self.velocities.copy(), "omegas": self.omegas.copy(),
            "step_count": np.array(self.step_count), "n_collisions": np.array(self.n_collisions),
            "removed_momentum": self.removed_momentum.copy(),
            "drift_log": np.array(self.drift_log, dtype=np.float64).reshape(-1, 3),
            # the solid map depends on the path when solid maps of touching spheres overlap
            # (input radius above the contact radius): kept, not rebuilt, on resume
            "owner": self.owner.copy(),
        }

    def load_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore :meth:`state` (same shape, dtype and number of spheres)."""
        f = np.asarray(state["f"])
        if f.shape != (19, *self.shape) or f.dtype != self.dtype:
            raise ValueError(f"checkpoint populations have shape {f.shape} and dtype {f.dtype}, "
                             f"expected {(19, *self.shape)} and {self.dtype}")
        self.positions = np.array(state["positions"], dtype=np.float64)
        self.velocities = np.array(state["velocities"], dtype=np.float64)
        self.omegas = np.array(state["omegas"], dtype=np.float64)
        self.step_count = int(state["step_count"])
        self.n_collisions = int(state["n_collisions"])
        self.removed_momentum = np.array(state.get("removed_momentum", np.zeros(3)), float)
        self.drift_log = [(int(s), float(p), float(g)) for s, p, g in
                          np.asarray(state.get("drift_log", np.zeros((0, 3)))).reshape(-1, 3)]
        owner = state.get("owner")
        if self.boundary == "psm":  # a function of the positions alone
            self._map_spheres()
        else:
            if owner is not None and np.shape(owner) == self.shape:
                owner = np.array(owner, dtype=np.int32)
            else:
                owner = np.empty(self.shape, dtype=np.int32)
                solid_map.mark_owner(owner, self.positions, self.radius)
            self.owner = owner
            self.solid_host = (owner >= 0).astype(np.uint8)
        # canonical on disk; the run goes on from the pushed layout (a permutation: bit for bit)
        self.f = self.ops.to_device(layout.from_canonical(f))
        self.pushed = True
