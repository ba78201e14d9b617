"""The DNS's own commands: ``hcsflow validate dns-drag|dns-random-drag|dns-settling|dns-momentum``
and ``hcsflow bench lbm|dns-coupled`` (``hcsflow run dns`` is the generic run command of every
method).

Registration is light: nothing here compiles kernels at import.
"""

from __future__ import annotations

import argparse
import contextlib
import json
from collections.abc import Iterator
from typing import Any


@contextlib.contextmanager
def _refused_as_config_error() -> Iterator[None]:
    """A ValueError of the backend (a bad argument, named in its message) becomes a
    ConfigError, which the command line reports as a usage error."""
    from hcsflow.schema import ConfigError

    try:
        yield
    except ConfigError:
        raise
    except ValueError as err:
        raise ConfigError(str(err)) from err


def _cmd_drag(args: argparse.Namespace) -> int:
    from hcsflow.backends.dns.validate import drag_validation

    with _refused_as_config_error():
        out = drag_validation(args.phi, args.resolution, nu=args.nu, magic=args.magic,
                              dtype=args.dtype, device=args.device, boundary=args.boundary)
    _print(out, args.json)
    return 0


def _cmd_random_drag(args: argparse.Namespace) -> int:
    from hcsflow.backends.dns.validate import random_array_validation

    with _refused_as_config_error():
        out = random_array_validation(args.phi, args.box_length, args.resolution,
                                      seeds=tuple(args.seeds), reynolds=args.reynolds,
                                      magic=args.magic, dtype=args.dtype, device=args.device)
    _print(out, args.json)
    return 0


def _cmd_settling(args: argparse.Namespace) -> int:
    from hcsflow.backends.dns.validate import settling_validation

    with _refused_as_config_error():
        out = settling_validation(args.phi, args.resolution, nu=args.nu, magic=args.magic,
                                  density_ratio=args.density_ratio, slip=args.slip,
                                  galilean=not args.no_galilean_correction, dtype=args.dtype,
                                  device=args.device, boundary=args.boundary)
    _print(out, args.json)
    return 0


def _cmd_momentum(args: argparse.Namespace) -> int:
    from hcsflow.backends.dns.validate import momentum_check

    with _refused_as_config_error():
        out = momentum_check(args.steps, galilean=args.galilean_correction, dtype=args.dtype,
                             device=args.device, boundary=args.boundary)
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


def _cmd_bench_coupled(args: argparse.Namespace) -> int:
    from hcsflow.backends.dns.bench import bench_coupled

    with _refused_as_config_error():
        out = bench_coupled(args.phi, args.box_length, args.resolution, args.dtype,
                            device=args.device, steps=args.steps, repeats=args.repeats,
                            boundary=args.boundary)
    _print(out, args.json)
    return 0


def _print(out: dict[str, Any], as_json: bool) -> None:
    if as_json:
        print(json.dumps(out))
    else:
        for key, value in out.items():
            print(f"{key}: {value}")


def _boundary_arg(p: argparse.ArgumentParser) -> None:
    from hcsflow.backends.dns.solver import BOUNDARIES

    p.add_argument("--boundary", choices=list(BOUNDARIES), default=BOUNDARIES[0],
                   help="link bounce-back (default) or the partially saturated method (CPU)")


def _lattice_args(p: argparse.ArgumentParser) -> None:
    from hcsflow.backends.dns.settings import DNSSettings

    defaults = DNSSettings()
    p.add_argument("--device", choices=["cpu", "cuda"], default=defaults.device)
    p.add_argument("--dtype", choices=["float64", "float32"], default=defaults.dtype)
    p.add_argument("--magic", type=float, default=defaults.magic,
                   help="TRT magic parameter Lambda (default 3/16)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def register_cli(validate: Any, bench: Any) -> None:
    """Add ``validate dns-drag|dns-random-drag|dns-settling|dns-momentum`` and
    ``bench lbm|dns-coupled``."""
    v = validate.add_parser("dns-drag", help="Stokes drag of a simple cubic array vs Zick & Homsy")
    v.add_argument("--phi", type=float, required=True, help="solids fraction, (0, 0.5)")
    v.add_argument("--resolution", type=int, default=10, help="nodes per diameter (default 10)")
    v.add_argument("--nu", type=float, default=1.0 / 6.0, help="lattice viscosity (default 1/6)")
    _lattice_args(v)
    _boundary_arg(v)
    v.set_defaults(func=_cmd_drag)

    v = validate.add_parser("dns-random-drag",
                            help="drag of fixed random arrays vs Beetstra et al. (2007)")
    v.add_argument("--phi", type=float, required=True, help="solids fraction, (0, 0.35]")
    v.add_argument("--box-length", type=float, default=5.0,
                   help="box side in diameters (default 5)")
    v.add_argument("--resolution", type=int, default=10, help="nodes per diameter (default 10)")
    v.add_argument("--reynolds", type=float, default=0.0,
                   help="aimed-at Re = rho_f d U/mu, U superficial (default 0: Stokes flow)")
    v.add_argument("--seeds", type=int, nargs="+", default=[1],
                   help="placement seeds, one run each (default 1)")
    _lattice_args(v)
    v.set_defaults(func=_cmd_random_drag)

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
    _boundary_arg(v)
    v.set_defaults(func=_cmd_settling)

    v = validate.add_parser("dns-momentum", help="fluid plus particle momentum conservation")
    v.add_argument("--steps", type=int, default=200)
    v.add_argument("--galilean-correction", action="store_true",
                   help="with the Wen et al. correction (not conservative)")
    _lattice_args(v)
    _boundary_arg(v)
    v.set_defaults(func=_cmd_momentum)

    b = bench.add_parser("lbm", help="MLUPS of the D3Q19 TRT kernel (fluid only or full step)")
    b.add_argument("--size", type=int, default=64, help="periodic box side in nodes")
    b.add_argument("--steps", type=int, default=20, help="timed steps (default 20)")
    b.add_argument("--with-particles", action="store_true", help="full step with spheres")
    b.add_argument("--phi", type=float, default=0.2, help="solids fraction with particles")
    b.add_argument("--resolution", type=int, default=8, help="nodes per diameter (particles)")
    _lattice_args(b)
    b.set_defaults(func=_cmd_bench)

    b = bench.add_parser("dns-coupled",
                         help="the coupled DNS step against the fluid sweep, in one process")
    b.add_argument("--phi", type=float, default=0.3, help="solids fraction (default 0.3)")
    b.add_argument("--box-length", type=float, default=8.0,
                   help="box side in particle diameters, L* (default 8)")
    b.add_argument("--resolution", type=int, default=10, help="nodes per diameter (default 10)")
    b.add_argument("--steps", type=int, default=10, help="timed steps per run (default 10)")
    b.add_argument("--repeats", type=int, default=3, help="runs, the best kept (default 3)")
    _lattice_args(b)
    _boundary_arg(b)
    b.set_defaults(func=_cmd_bench_coupled)
