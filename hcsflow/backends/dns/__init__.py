"""Particle-resolved DNS of the gas-solid HCS: D3Q19 TRT lattice Boltzmann with moving spheres.

Modules: :mod:`.lattice` (D3Q19 constants, TRT rates), :mod:`.kernels_cpu` (numba, parallel
CPU), :mod:`.kernels_cuda` (numba.cuda), :mod:`.particles` (bounce-back, momentum exchange,
refill, lubrication, hard-sphere collisions), :mod:`.solver` (units, time step),
:mod:`.hcs` (the HCS run: output contract, progress, checkpoints, resume), :mod:`.validate`
(drag of a simple cubic array against Zick & Homsy, momentum),
:mod:`.bench` (MLUPS).

Status (what is implemented and how it is tested):

* Fluid: D3Q19 TRT (magic parameter, default 3/16), periodic, float64/float32, fused
  pull-stream-collide kernels on CPU (numba) and CUDA (numba.cuda; tested only in numba's CUDA
  simulator on tiny grids, against the CPU kernels - no GPU run has been made). Checked against
  a plain numpy implementation (round-off), shear-wave viscosity, Poiseuille flow (exact with
  Lambda = 3/16).
* Particles: link bounce-back on moving spheres, momentum exchange with optional Wen et al.
  Galilean correction (on by default; it breaks exact momentum conservation by O(u^2), see
  Peng et al. 2017), refill of uncovered nodes, covering, lubrication below a gap cut-off with
  roughness ``epsilon``, event-driven hard-sphere collisions within a step with restitution.
* Validation commands: ``validate dns-drag`` (Zick & Homsy; measured at 10 nodes per diameter:
  -0.2% at phi = 0.131, -1.2% at phi = 0.245), ``dns-settling`` (a free sphere settling
  through the periodic cell: -1.5% at phi = 0.131) and ``dns-momentum`` (round-off without the
  Galilean correction).
* Drift removal (the paper's flux renormalisation) every ``drift_interval`` t*.
* Gas-solid HCS (phi 0.2, e 0.9, Re_T0 5, L* 8, resolution 8): the mean of three replicates
  within 8.7% of the HCSt closed form (target 15%; one replicate scatters by about 5%).
* Known gap: the CUDA path has never run on a GPU (only in numba's simulator).
* Run command ``run dns`` (contract output, checkpoints and resume, progress lines) and
  ``bench lbm``.

Command-line registration is light: nothing here compiles kernels at import.
"""

from __future__ import annotations

import argparse
import contextlib
import json
from collections.abc import Iterator
from typing import Any

_SCHEMA_DEFAULTS = {"resolution": 8, "magic": 0.1875, "device": "cpu", "dtype": "float64"}


def _checked(args: argparse.Namespace) -> None:
    """The case and the numerical settings against the config schema's ranges."""
    from hcsflow.config import check_case_arguments, check_setting

    check_case_arguments(args)
    for key in ("resolution", "magic", "velocity_scale", "output_interval", "lub_cutoff",
                "epsilon", "drift_interval"):
        check_setting("dns", key, getattr(args, key), "--" + key.replace("_", "-"))


@contextlib.contextmanager
def _refused_as_config_error() -> Iterator[None]:
    """A ValueError of the backend (a bad argument, named in its message) becomes a
    ConfigError, which the command line reports as a usage error."""
    from hcsflow.config import ConfigError

    try:
        yield
    except ConfigError:
        raise
    except ValueError as err:
        raise ConfigError(str(err)) from err


def _cmd_run(args: argparse.Namespace) -> int:
    from hcsflow.backends.dns.hcs import main_run

    _checked(args)
    with _refused_as_config_error():
        return main_run(args)


def _cmd_drag(args: argparse.Namespace) -> int:
    from hcsflow.backends.dns.validate import drag_validation

    with _refused_as_config_error():
        out = drag_validation(args.phi, args.resolution, nu=args.nu, magic=args.magic,
                              dtype=args.dtype, device=args.device)
    _print(out, args.json)
    return 0


def _cmd_settling(args: argparse.Namespace) -> int:
    from hcsflow.backends.dns.validate import settling_validation

    with _refused_as_config_error():
        out = settling_validation(args.phi, args.resolution, nu=args.nu, magic=args.magic,
                                  density_ratio=args.density_ratio, slip=args.slip,
                                  galilean=not args.no_galilean_correction, dtype=args.dtype,
                                  device=args.device)
    _print(out, args.json)
    return 0


def _cmd_momentum(args: argparse.Namespace) -> int:
    from hcsflow.backends.dns.validate import momentum_check

    out = momentum_check(args.steps, galilean=args.galilean_correction, dtype=args.dtype,
                         device=args.device)
    _print(out, args.json)
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from hcsflow.backends.dns.bench import bench_lbm

    with _refused_as_config_error():
        out = bench_lbm(args.size, args.dtype, device=args.device, steps=args.steps,
                        with_particles=args.with_particles, phi=args.phi,
                        resolution=args.resolution)
    _print(out, args.json)
    return 0


def _print(out: dict[str, Any], as_json: bool) -> None:
    if as_json:
        print(json.dumps(out))
    else:
        for key, value in out.items():
            print(f"{key}: {value}")


def _lattice_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--device", choices=["cpu", "cuda"], default=_SCHEMA_DEFAULTS["device"])
    p.add_argument("--dtype", choices=["float64", "float32"], default=_SCHEMA_DEFAULTS["dtype"])
    p.add_argument("--magic", type=float, default=_SCHEMA_DEFAULTS["magic"],
                   help="TRT magic parameter Lambda (default 3/16)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def register_cli(run: Any, validate: Any, bench: Any) -> None:
    """Add ``run dns``, ``validate dns-drag|dns-settling|dns-momentum`` and ``bench lbm``."""
    p = run.add_parser("dns", help="particle-resolved DNS (lattice Boltzmann) of the HCS")
    p.add_argument("--phi", type=float, required=True, help="solids fraction, (0, 0.5)")
    p.add_argument("--restitution", type=float, required=True, help="restitution e, (0, 1]")
    p.add_argument("--re-t0", type=float, required=True, help="Re_T0 = rho_f d sqrt(T0)/mu_f")
    p.add_argument("--box-length", type=float, required=True, help="L* = L/d")
    p.add_argument("--t-end", type=float, required=True, help="last t* = t sqrt(T0)/d")
    p.add_argument("--seed", type=int, required=True, help="study seed")
    p.add_argument("--replicate", type=int, default=0, help="replicate index (default 0)")
    p.add_argument("--resolution", type=int, default=_SCHEMA_DEFAULTS["resolution"],
                   help="lattice nodes per diameter (default 8)")
    p.add_argument("--rho-star", type=float, default=1000.0, help="rho_s/rho_f (default 1000)")
    p.add_argument("--initial", help="shared initial-state netCDF (default: generate from seed)")
    p.add_argument("--velocity-scale", type=float, default=0.03,
                   help="sqrt(T0) in lattice units (default 0.03, particle Mach 0.09)")
    p.add_argument("--output-interval", type=float, default=1.0,
                   help="t* between outputs (default 1)")
    p.add_argument("--lub-cutoff", type=float, default=0.5,
                   help="gap below which lubrication acts, lattice units (default 0.5)")
    p.add_argument("--epsilon", type=float, default=0.01,
                   help="lubrication roughness cut-off, units of d (default 0.01)")
    p.add_argument("--drift-interval", type=float, default=1.0,
                   help="t* between removals of the mean particle and fluid momentum "
                        "(default 1; 0 turns it off)")
    p.add_argument("--no-galilean-correction", action="store_true",
                   help="Ladd's momentum exchange without the Wen et al. correction")
    p.add_argument("--checkpoint-every", type=float, default=600.0,
                   help="wall seconds between checkpoints (default 600)")
    p.add_argument("--out", required=True, help="run netCDF to write")
    p.add_argument("--device", choices=["cpu", "cuda"], default="cpu")
    p.add_argument("--dtype", choices=["float64", "float32"], default="float64")
    p.add_argument("--magic", type=float, default=_SCHEMA_DEFAULTS["magic"],
                   help="TRT magic parameter (default 3/16)")
    p.set_defaults(func=_cmd_run)

    v = validate.add_parser("dns-drag", help="Stokes drag of a simple cubic array vs Zick & Homsy")
    v.add_argument("--phi", type=float, required=True, help="solids fraction, (0, 0.5)")
    v.add_argument("--resolution", type=int, default=10, help="nodes per diameter (default 10)")
    v.add_argument("--nu", type=float, default=1.0 / 6.0, help="lattice viscosity (default 1/6)")
    _lattice_args(v)
    v.set_defaults(func=_cmd_drag)

    v = validate.add_parser("dns-settling",
                            help="a sphere settling through a simple cubic array's cell")
    v.add_argument("--phi", type=float, required=True, help="solids fraction, (0, 0.5)")
    v.add_argument("--resolution", type=int, default=10, help="nodes per diameter (default 10)")
    v.add_argument("--nu", type=float, default=1.0 / 6.0, help="lattice viscosity (default 1/6)")
    v.add_argument("--density-ratio", type=float, default=4.0,
                   help="rho_s/rho_f of the sphere (default 4)")
    v.add_argument("--slip", type=float, default=1e-3,
                   help="aimed-at slip velocity, lattice units (default 1e-3)")
    v.add_argument("--no-galilean-correction", action="store_true",
                   help="Ladd's momentum exchange without the Wen et al. correction")
    _lattice_args(v)
    v.set_defaults(func=_cmd_settling)

    v = validate.add_parser("dns-momentum", help="fluid plus particle momentum conservation")
    v.add_argument("--steps", type=int, default=200)
    v.add_argument("--galilean-correction", action="store_true",
                   help="with the Wen et al. correction (not conservative)")
    _lattice_args(v)
    v.set_defaults(func=_cmd_momentum)

    b = bench.add_parser("lbm", help="MLUPS of the D3Q19 TRT kernel (fluid only or full step)")
    b.add_argument("--size", type=int, default=64, help="periodic box side in nodes")
    b.add_argument("--steps", type=int, default=20, help="timed steps (default 20)")
    b.add_argument("--with-particles", action="store_true", help="full step with spheres")
    b.add_argument("--phi", type=float, default=0.2, help="solids fraction with particles")
    b.add_argument("--resolution", type=int, default=8, help="nodes per diameter (particles)")
    _lattice_args(b)
    b.set_defaults(func=_cmd_bench)
