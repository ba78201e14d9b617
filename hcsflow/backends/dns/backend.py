"""The particle-resolved DNS as a :class:`~hcsflow.backends.base.Backend`.

The paper's DNS criterion: five replicates to ``t* = 200``; a size is unstable if any replicate
reaches ``R1/R2 >= 1``; ``L*_c`` is the smallest unstable size with a symmetric error bar, the
distance to the largest stable size below it.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

from hcsflow.backends.base import Estimate
from hcsflow.backends.dns.settings import DNSSettings
from hcsflow.case import RunCase
from hcsflow.criteria.rules import RatioCriterion
from hcsflow.schema import ConfigError
from hcsflow.snapshot import final_state_path

#: Lattice node updates per second of the fluid kernel per thread: on the CPU the in-place
#: float64 kernel from main memory on this project's 2-core machines (155 MLUPS on two threads
#: at 160^3, BENCHMARKS.md); on a GPU a guess until ``scripts/gpu_check.sh`` has measured one
#: (the coupled CUDA step makes no host-device copies, so it should run near this rate).
_NODE_UPDATES_PER_S = {"cpu": 7.5e7, "cuda": 2e8}

#: The particle side of a CPU step (links and bounce-back inside the sweep, lubrication,
#: collisions, solid map) in seconds per sphere and step on two threads at 8 nodes per d, with
#: the coupled sweep (`hcsflow bench dns-coupled`, BENCHMARKS.md): 52 us at 160^3 (L* 20, phi
#: 0.2, 3056 spheres, populations in main memory as in the paper's larger boxes; 187 ms per step
#: against 28 ms for the fluid sweep). Boxes that fit in the L3 cache run faster per sphere (36
#: us at L* 12, 96^3, phi 0.3; 62 us at 10 nodes per d on 120^3), so the estimate is high
#: there. Its links grow with the sphere's surface in nodes: the estimate scales it with
#: ``(resolution / 8)^2``.
_SECONDS_PER_SPHERE = 5.2e-5

#: A step with the partially saturated method (``dns.boundary: psm``) against a bounce-back
#: step of the same case: 0.44-0.49 measured at phi 0.3, L* 8 and 12, 10 nodes per d, one and
#: two threads (`hcsflow bench dns-coupled --boundary`, BENCHMARKS.md, 2026-12-25).
_PSM_STEP_FACTOR = 0.5

_START_SECONDS = 3.0


def checkpoint_path(out: str | os.PathLike[str]) -> Path:
    """Checkpoint file of the run writing ``out``: ``<out>.ckpt.npz`` beside it."""
    out = Path(out)
    return out.with_name(out.name + ".ckpt.npz")


class DnsBackend:
    """D3Q19 two-relaxation-time lattice Boltzmann with moving spheres (:mod:`.hcs`)."""

    name = "dns"
    title = "particle-resolved DNS (lattice Boltzmann) of the HCS"
    settings_type = DNSSettings
    criterion = RatioCriterion(
        paper_rules={"time_rule": "by_t_end", "replicate_rule": "any"},
        error_convention="symmetric",
    )

    #: the kind of its final state (hcsflow.snapshot)
    state_kind = "particles"
    paper_setup = "5 replicates to t* 200 at about 10 nodes per d"

    def resolution(self, settings: Any) -> str:
        return f"{settings.resolution} nodes per d"

    def check(self, case: RunCase, settings: Any) -> None:
        from hcsflow.backends.dns.radius import run_radii
        from hcsflow.backends.dns.solver import dns_units

        try:
            dns_units(settings.resolution, case.box_length, case.re_t0, case.rho_star,
                      velocity_scale=settings.velocity_scale, magic=settings.magic,
                      output_interval=settings.output_interval,
                      lub_cutoff=settings.lub_cutoff, epsilon=settings.epsilon)
            run_radii(settings.resolution, settings.radius_calibration)
            if settings.boundary == "psm" and settings.device != "cpu":
                raise ValueError(f"dns.boundary = 'psm' runs on the CPU only, not dns.device = "
                                 f"{settings.device!r}")
        except ValueError as err:
            raise ConfigError(f"DNS at box_length = {case.box_length:g}: {err}") from None

    def estimate(self, case: RunCase, settings: Any) -> Estimate:
        from hcsflow.placement import n_particles

        # one lattice step advances t* by velocity_scale / resolution
        nodes = (case.box_length * settings.resolution) ** 3
        steps = case.t_end * settings.resolution / settings.velocity_scale
        threads = 1 if settings.device == "cuda" else 2
        rate = _NODE_UPDATES_PER_S[settings.device] * threads
        outputs = case.t_end / settings.output_interval + 1
        n = n_particles(case.phi, case.box_length)
        per_step = nodes / rate
        if settings.device == "cpu":
            per_step += _SECONDS_PER_SPHERE * n * (settings.resolution / 8.0) ** 2
        if settings.boundary == "psm":
            per_step *= _PSM_STEP_FACTOR
        return Estimate(
            seconds=_START_SECONDS + steps * per_step,
            mem_mb=int(300 + nodes * 19 * 8 * 2.5 / 1e6), threads=threads,
            gpus=1 if settings.device == "cuda" else 0,
            disk_mb=(outputs * 2e3 + n * 100) / 1e6 + 0.1, work_mb=nodes * 19 * 8 * 1.2 / 1e6,
            note=f"{nodes:.3g} nodes and {n} spheres x {steps:.3g} steps at "
                 f"{per_step:.3g} s per step ({rate:.2g} fluid node updates/s"
                 + (f", x {_PSM_STEP_FACTOR:g} for psm" if settings.boundary == "psm" else "")
                 + "), "
                 f"+ {_START_SECONDS:g} s")

    def add_run_options(self, parser: argparse.ArgumentParser) -> tuple[str, ...]:
        return ()

    def run(self, case: RunCase, settings: Any, initial: str | os.PathLike[str] | None,
            out: str | os.PathLike[str], *, threads: int = 1) -> None:
        """Run with ``threads`` numba threads; checkpoints go to ``<out>.ckpt.npz`` and are
        removed once the run file is written."""
        import numba

        from hcsflow.backends.dns.hcs import run_hcs
        from hcsflow.output import write_run

        self.check(case, settings)
        numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
        ckpt = checkpoint_path(out)
        ds = run_hcs(
            phi=case.phi, restitution=case.restitution, re_t0=case.re_t0,
            box_length=case.box_length, t_end=case.t_end, seed=case.seed,
            replicate=case.replicate, resolution=settings.resolution, rho_star=case.rho_star,
            device=settings.device, dtype=settings.dtype, initial=initial,
            magic=settings.magic, velocity_scale=settings.velocity_scale,
            output_interval=settings.output_interval, lub_cutoff=settings.lub_cutoff,
            epsilon=settings.epsilon, galilean=settings.galilean_correction,
            drift_interval=settings.drift_interval,
            radius_calibration=settings.radius_calibration, boundary=settings.boundary,
            checkpoint=ckpt,
            checkpoint_every=60.0 * settings.checkpoint_minutes,
            final_state=final_state_path(out),
        )
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        write_run(ds, out)
        if ckpt.exists():
            ckpt.unlink()

    def register_cli(self, validate: Any, bench: Any) -> None:
        from hcsflow.backends.dns import modes
        from hcsflow.backends.dns.cli import register_cli

        register_cli(validate, bench)
        modes.add_validate_parser(validate)


BACKEND = DnsBackend()
