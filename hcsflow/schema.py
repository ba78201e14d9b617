"""The config schema and the checks of single values against it: the layer every other module
may import (it imports nothing of the package but :mod:`hcsflow.placement`).

The schema (package data ``schemas/config.schema.yaml``; ``workflow/schemas/`` links to it)
gives every key a description, type, range and default. :func:`check_value`,
:func:`check_setting` and :func:`check_case_arguments` refuse a bad value with a
:class:`ConfigError` that names it and the allowed range in the words of the config's checks
(:mod:`hcsflow.config`), so that a command line refuses what a config refuses. Also here: what
random sequential addition can place (:data:`PHI_RSA_MAX`, the particle count), checked for
every run's initial state.
"""

from __future__ import annotations

import functools
import math
import os
from importlib import resources
from pathlib import Path
from typing import Any

import jsonschema
import yaml

from hcsflow.placement import SEED_MAX

#: The config schema, package data (``workflow/schemas/config.schema.yaml`` links to it).
SCHEMA_PATH = Path(str(resources.files("hcsflow") / "schemas" / "config.schema.yaml"))
#: Largest ``phi`` (exclusive) of a run, requested and realised (``N (pi/6) / L*^3``): random
#: sequential addition (:mod:`hcsflow.placement`), which makes every method's initial state,
#: jams near 0.384 and fails within its attempt budget from about 0.36 on. Measured, 30-40
#: seeds each: no failure up to a realised 0.3549 at L* >= 6; 3-20% of the seeds fail at a
#: realised 0.356-0.3685 in boxes of L* 3-5 (and 15% at 0.354 with L* 3.5).
PHI_RSA_MAX = 0.355
#: Fewest and most particles of a run's initial state, ``N = round(phi L*^3 / (pi/6))``: at least
#: 2 for a zero-mean velocity field with T = 1, at most what a 32-bit particle index holds.
N_PARTICLES_MIN, N_PARTICLES_MAX = 2, 2**31 - 1


def _is_number(checker: Any, instance: Any) -> bool:
    """JSON-schema ``number``: a real number that is finite (YAML's .nan and .inf are not)."""
    if isinstance(instance, bool) or not isinstance(instance, (int, float)):
        return False
    return isinstance(instance, int) or math.isfinite(instance)


def _is_integer(checker: Any, instance: Any) -> bool:
    """JSON-schema ``integer``: an int (not 2.0, which ``range()`` and the solvers refuse)."""
    return isinstance(instance, int) and not isinstance(instance, bool)


#: The validator of configs and of single values: draft 2020-12 with finite numbers and strict
#: integers.
Validator = jsonschema.validators.extend(
    jsonschema.Draft202012Validator,
    type_checker=jsonschema.Draft202012Validator.TYPE_CHECKER.redefine_many(
        {"number": _is_number, "integer": _is_integer}),
)


class ConfigError(ValueError):
    """A configuration value is missing, misspelt or out of range."""


@functools.lru_cache(maxsize=4)
def load_schema(path: str | os.PathLike[str] = SCHEMA_PATH) -> dict[str, Any]:
    """Read the configuration schema (YAML form of a JSON schema, draft 2020-12), once.

    The returned dict is shared between callers: read it, never change it.
    """
    with open(path) as fh:
        return yaml.safe_load(fh)


def resolve(schema: dict[str, Any], root: dict[str, Any]) -> dict[str, Any]:
    """Inline a local ``$ref`` (``#/$defs/...``); sibling keys override the target's."""
    ref = schema.get("$ref")
    if ref is None:
        return schema
    if not ref.startswith("#/"):
        raise ValueError(f"only local $ref is supported in the config schema, got {ref!r}")
    target: Any = root
    for part in ref[2:].split("/"):
        target = target[part]
    merged = dict(resolve(target, root))
    merged.update({k: v for k, v in schema.items() if k != "$ref"})
    return merged


def range_text(schema: dict[str, Any], root: dict[str, Any] | None = None) -> str:
    """The allowed values of a schema node in words, e.g. ``in (0, 0.5)`` or ``one of [...]``
    (``root``: the schema that resolves the ``$ref`` of a list's items)."""
    if "enum" in schema:
        return f"one of {schema['enum']}"
    lo_key = "exclusiveMinimum" if "exclusiveMinimum" in schema else "minimum"
    hi_key = "exclusiveMaximum" if "exclusiveMaximum" in schema else "maximum"
    lo, hi = schema.get(lo_key), schema.get(hi_key)
    kind = schema.get("type", "value")
    if kind == "array":
        items = schema.get("items")
        text = f"a list of at least {schema.get('minItems', 0)} item(s)"
        if isinstance(items, dict):
            text += f", each {range_text(resolve(items, root) if root else items, root)}"
        return text
    kind = {"number": "a number", "integer": "an integer", "string": "a string",
            "object": "a mapping", "boolean": "true or false"}.get(kind, kind)
    if lo is not None and hi is not None:
        left = "(" if lo_key == "exclusiveMinimum" else "["
        right = ")" if hi_key == "exclusiveMaximum" else "]"
        return f"{kind} in {left}{lo}, {hi}{right}"
    if lo is not None:
        return f"{kind} {'>' if lo_key == 'exclusiveMinimum' else '>='} {lo}"
    if hi is not None:
        return f"{kind} {'<' if hi_key == 'exclusiveMaximum' else '<='} {hi}"
    if "pattern" in schema:
        return f"{kind} matching {schema['pattern']}"
    return kind


def finite_text(value: Any) -> str:
    """``"finite, "`` for a NaN or infinite number (which no key allows), else nothing."""
    return "finite, " if isinstance(value, float) and not math.isfinite(value) else ""


def rsa_phi_problem(phi: float) -> str | None:
    """Why random sequential addition cannot make a state at ``phi``, or None."""
    if phi < PHI_RSA_MAX:
        return None
    return (f"a run's phi must be a number in (0, {PHI_RSA_MAX:g}): random sequential addition, "
            f"which makes every method's initial state, does not reliably reach phi >= "
            f"{PHI_RSA_MAX:g} within its attempt budget (it fails from about 0.36 on and jams "
            "near 0.384)")


def n_particles_problem(phi: float, box_length: float) -> str | None:
    """Why ``phi`` and ``box_length`` give no usable particle count or realised fraction
    (above :data:`PHI_RSA_MAX` when N is rounded up in a small box), or None."""
    volume = math.pi / 6.0
    try:
        cube = float(box_length) ** 3
    except OverflowError:
        cube = math.inf
    n = phi * cube / volume
    if not N_PARTICLES_MIN - 0.5 <= n < N_PARTICLES_MAX:
        return (f"phi = {phi:g} and box_length = {box_length:g} give N = round(phi L*^3/(pi/6))"
                f" = {n:.4g} particles, and a run's initial state needs N in "
                f"[{N_PARTICLES_MIN}, {N_PARTICLES_MAX}]")
    realised = round(n) * volume / cube
    if realised >= PHI_RSA_MAX:
        return (f"phi = {phi:g} and box_length = {box_length:g} give N = {round(n)} particles, a "
                f"realised solids fraction N (pi/6)/L*^3 = {realised:.4f}, which random "
                f"sequential addition cannot reach reliably: it must be below {PHI_RSA_MAX:g} "
                "(choose a slightly smaller phi or another box_length)")
    return None


def check_initial_state_arguments(phi: float, box_length: float, seed: int | None = None,
                                  labels: tuple[str, str, str] = ("--phi", "--box-length",
                                                                  "--seed")) -> None:
    """ConfigError, naming the option by ``labels``, unless a run's initial state can be made
    at ``phi`` and ``box_length`` (as the config checks every study's) and ``seed`` fits."""
    problem = rsa_phi_problem(phi)
    if problem:
        raise ConfigError(f"{labels[0]} = {phi!r} is not allowed: {problem}")
    problem = n_particles_problem(phi, box_length)
    if problem:
        raise ConfigError(f"{labels[1]} = {box_length!r} is not allowed with {labels[0]} = "
                          f"{phi!r}: {problem}")
    if seed is not None and not 0 <= seed <= SEED_MAX:
        raise ConfigError(f"{labels[2]} = {seed!r} is not allowed: it must be an integer in "
                          f"[0, {SEED_MAX}]")


def check_value(key: str, value: Any, label: str | None = None) -> Any:
    """Check one value against the schema's definition of ``key`` (``phi``, ``restitution``, ...).

    Used by the command line so that it refuses the same values with the same words as the
    config. ``label`` is how the key is named in the message (e.g. ``--phi``).
    """
    root = load_schema()
    defs = root["$defs"]
    if key not in defs:
        raise KeyError(f"no schema definition for {key!r}; known: {sorted(defs)}")
    node = resolve(defs[key], root)
    for v in value if isinstance(value, list) else [value]:
        _check_node(node, v, label or key)
    return value


def _check_node(node: dict[str, Any], value: Any, label: str) -> None:
    """ConfigError naming ``label`` and the range unless ``value`` fits the schema ``node``."""
    if not Validator(node).is_valid(value):
        raise ConfigError(f"{label} = {value!r} is not allowed: it must be "
                          f"{finite_text(value)}{range_text(node)}")


def section_schema(section: str) -> dict[str, dict[str, Any]]:
    """The schema of each key of a method's settings section (``$ref`` resolved), in order."""
    root = load_schema()
    try:
        props = root["properties"][section]["properties"]
    except KeyError:
        raise KeyError(f"no schema section {section!r}") from None
    return {key: resolve(node, root) for key, node in props.items()}


def check_setting(section: str, key: str, value: Any, label: str | None = None) -> Any:
    """Check one numerical setting against the schema's ``<section>.<key>`` (e.g. ``dns``,
    ``drift_interval``), so that a command line refuses what the config refuses, in the same
    words. ``label`` names it in the message (e.g. ``--drift-interval``)."""
    root = load_schema()
    try:
        node = root["properties"][section]["properties"][key]
    except KeyError:
        raise KeyError(f"no schema entry {section}.{key}") from None
    _check_node(resolve(node, root), value, label or f"{section}.{key}")
    return value


CASE_ARGUMENTS = ("phi", "restitution", "re_t0", "box_length", "rho_star", "t_end")


def check_case_arguments(args: Any, keys: tuple[str, ...] = CASE_ARGUMENTS) -> None:
    """Check a command line's case arguments (an argparse namespace) against the schema.

    Each of ``keys`` present on ``args`` is checked as :func:`check_value` does, and named in
    the message by its option, e.g. ``--re-t0``.
    """
    for key in keys:
        if hasattr(args, key):
            check_value(key, getattr(args, key), "--" + key.replace("_", "-"))
    # a run (it has a box) starts from a random particle state, unless it starts uniform
    if ("phi" in keys and "box_length" in keys and hasattr(args, "phi")
            and hasattr(args, "box_length") and getattr(args, "initial", None) != "uniform"):
        check_initial_state_arguments(args.phi, args.box_length, getattr(args, "seed", None))
