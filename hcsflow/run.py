"""Running one case of any method: ``hcsflow run <method>`` and ``hcsflow run-case``.

Both go through the method's :class:`~hcsflow.backends.base.Backend`:

- ``hcsflow run <method>`` (one parser per entry of :data:`hcsflow.backends.BACKENDS`) takes
  the case (``--phi``, ``--restitution``, ``--re-t0``, ``--box-length``, ``--t-end``,
  ``--rho-star``, ``--seed``, ``--replicate``), every numerical setting of the method (one flag
  per key of its config section, with the schema's default, range and description), the shared
  initial state (``--initial``), ``--out``, ``--threads`` and the method's own run options;
- ``hcsflow run-case --spec SPEC`` takes the same as one JSON object (:func:`run_spec`), which
  is what the workflow's run rule passes: the case and settings come from the prepared config,
  not from file names.

A bad value is refused before the solver starts, naming the option and its range (exit 2); a
failed solver run exits 1 and says where its log was kept.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from hcsflow.backends import BACKENDS, cli_name
from hcsflow.backends.base import SolverFailed
from hcsflow.case import RunCase
from hcsflow.schema import (
    CASE_ARGUMENTS,
    ConfigError,
    check_case_arguments,
    check_setting,
    section_schema,
)

#: Case fields of a run spec (:class:`hcsflow.case.RunCase`).
CASE_FIELDS: tuple[str, ...] = (*CASE_ARGUMENTS, "seed", "replicate")


def run_spec(method: str, case: RunCase | dict[str, Any], settings: dict[str, Any]) -> str:
    """The JSON of one run: ``{"method", "case": {...}, "settings": {...}}`` (sorted keys)."""
    fields = case if isinstance(case, dict) else {k: getattr(case, k) for k in CASE_FIELDS}
    return json.dumps({"method": method, "case": {k: fields[k] for k in CASE_FIELDS},
                       "settings": dict(settings)}, sort_keys=True)


def read_spec(text: str) -> tuple[str, RunCase, Any]:
    """``(method, case, settings)`` of a run spec (JSON text, or the path of a JSON file)."""
    raw = json.loads(text if text.lstrip().startswith("{") else Path(text).read_text())
    method = raw.get("method")
    if method not in BACKENDS:
        raise ConfigError(f"run spec: method {method!r} is not one of {list(BACKENDS)}")
    backend = BACKENDS[method]
    case = RunCase(**raw["case"])
    settings = backend.settings_type.from_mapping(raw.get("settings", {}))
    return method, case, settings


def _add_case_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--phi", type=float, required=True, help="mean solids fraction, (0, 0.5)")
    p.add_argument("--restitution", type=float, required=True, help="restitution e, (0, 1]")
    p.add_argument("--re-t0", type=float, default=5.0,
                   help="initial thermal Reynolds number rho_f d sqrt(T0)/mu_f (default 5)")
    p.add_argument("--box-length", type=float, required=True, help="L* = L/d")
    p.add_argument("--t-end", type=float, required=True, help="last t* = t sqrt(T0)/d")
    p.add_argument("--rho-star", type=float, default=1000.0, help="rho_s/rho_f (default 1000)")
    p.add_argument("--seed", type=int, default=0, help="study seed (default 0)")
    p.add_argument("--replicate", type=int, default=0, help="replicate index (default 0)")


def _add_settings_args(p: argparse.ArgumentParser, section: str) -> None:
    """One flag per setting of the schema's ``section``: ``--key`` (``--no-key`` for a switch
    that is on by default), default, range and description from the schema."""
    group = p.add_argument_group(f"numerical settings (the config's {section}: section)")
    for key, node in section_schema(section).items():
        flag = "--" + key.replace("_", "-")
        text = " ".join(node.get("description", "").split()).replace("%", "%%")
        if node["type"] == "boolean":
            if node["default"]:
                group.add_argument("--no-" + key.replace("_", "-"), dest=key,
                                   action="store_false", help=f"switch off: {text}")
            else:
                group.add_argument(flag, dest=key, action="store_true", help=text)
            continue
        kind = {"number": float, "integer": int, "string": str}[node["type"]]
        if "enum" in node:
            text += f" One of {node['enum']}."
        group.add_argument(flag, dest=key, type=kind, default=node["default"],
                           help=text + " (default: %(default)s)")


def _settings_from_args(args: argparse.Namespace, method: str) -> Any:
    backend = BACKENDS[method]
    values = {}
    for key in section_schema(method):
        value = getattr(args, key)
        check_setting(method, key, value, "--" + key.replace("_", "-"))
        values[key] = value
    return backend.settings_type(**values)


def _case_from_args(args: argparse.Namespace) -> RunCase:
    check_case_arguments(args)  # names the option (--phi, ...) in its message
    for key in ("seed", "replicate"):
        if getattr(args, key) < 0:
            raise ConfigError(f"--{key} = {getattr(args, key)} is not allowed: must be >= 0")
    return RunCase(**{k: getattr(args, k) for k in CASE_FIELDS})


def _check_run_args(args: argparse.Namespace) -> None:
    if args.threads < 1:
        raise ConfigError(f"--threads = {args.threads} is not allowed: must be an integer >= 1")
    initial = args.initial
    if initial is not None and not Path(initial).is_file() and initial not in args.initial_kinds:
        raise ConfigError(f"--initial = {initial!r} does not exist")


def _execute(method: str, case: RunCase, settings: Any, args: argparse.Namespace,
             options: dict[str, Any]) -> int:
    backend = BACKENDS[method]
    backend.check(case, settings)
    try:
        backend.run(case, settings, args.initial, args.out, threads=args.threads, **options)
    except SolverFailed as err:
        print(f"hcsflow: error: {err}", file=sys.stderr)
        return 1
    print(f"wrote {args.out}")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    _check_run_args(args)
    case = _case_from_args(args)
    settings = _settings_from_args(args, args.method_name)
    options = {name: getattr(args, name) for name in args.run_options}
    return _execute(args.method_name, case, settings, args, options)


def _cmd_run_case(args: argparse.Namespace) -> int:
    method, case, settings = read_spec(args.spec)
    args.initial_kinds = ()
    _check_run_args(args)
    return _execute(method, case, settings, args, {})


def _add_io_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--initial", default=None,
                   help="the shared initial-state netCDF (default: generated from --seed and "
                        "--replicate)")
    p.add_argument("--out", type=Path, required=True, help="run file (netCDF) to write")
    p.add_argument("--threads", "--np", dest="threads", type=int, default=1,
                   help="threads or MPI ranks (default 1)")


def register(sub: Any) -> None:
    """Add ``run <method>`` for every method and ``run-case`` to the top-level sub-parsers."""
    run = sub.add_parser("run", help="run one simulation").add_subparsers(
        dest="method", required=True, metavar="METHOD")
    for name in BACKENDS:
        backend = BACKENDS[name]
        p = run.add_parser(cli_name(name), help=backend.title,
                           description=f"One {backend.title} run of the gas-solid HCS.")
        _add_case_args(p)
        _add_io_args(p)
        _add_settings_args(p, name)
        options = backend.add_run_options(p)
        p.set_defaults(func=_cmd_run, method_name=name, run_options=tuple(options),
                       initial_kinds=getattr(backend, "initial_kinds", ()))
    p = sub.add_parser("run-case", help="run one case given as a JSON run spec (the workflow's "
                       "run rule)")
    p.add_argument("--spec", required=True,
                   help="JSON {method, case: {phi, restitution, re_t0, box_length, t_end, "
                        "rho_star, seed, replicate}, settings: {...}} or a file holding it")
    _add_io_args(p)
    p.set_defaults(func=_cmd_run_case)
