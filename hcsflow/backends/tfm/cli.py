"""The KT-TFM's own command: ``hcsflow bench tfm`` prints
:func:`hcsflow.backends.tfm.study.benchmark` as JSON (``hcsflow run tfm`` is the generic run
command of every method, :mod:`hcsflow.run`).
"""

from __future__ import annotations

import argparse
import json
from typing import Any


def _cmd_bench(args: argparse.Namespace) -> int:
    from hcsflow.backends.tfm.study import benchmark
    from hcsflow.schema import ConfigError

    if min(args.np) < 1:
        raise ConfigError(f"--np = {args.np} is not allowed: every rank count must be >= 1")
    result = benchmark(box_length=args.box_length, t_end=args.t_end, n_procs=args.np)
    print(json.dumps(result, indent=2))
    return 0


def register_cli(validate: Any, bench: Any) -> None:
    """Add ``bench tfm``."""
    b = bench.add_parser("tfm", help="KT-TFM solver speed, serial and parallel")
    b.add_argument("--box-length", type=float, default=16.0, help="box side L/d (16)")
    b.add_argument("--t-end", type=float, default=1.0, help="t* to run (1)")
    b.add_argument("--np", type=int, nargs="+", default=[1, 2], help="rank counts (1 2)")
    b.set_defaults(func=_cmd_bench)
