"""Study configuration: loading, defaults and validation against the JSON schema.

The schema lives in ``workflow/schemas/config.schema.yaml``; it gives every key a description,
type, range and default. :func:`load_config` and :func:`prepare_config` refuse a bad value
with a :class:`ConfigError` that names the key, the value and the allowed range, so that both
``snakemake`` (dry runs included) and ``hcsflow`` stop before any job starts.
"""

from __future__ import annotations

import copy
import difflib
import functools
import itertools
import math
import os
from collections.abc import Iterator
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import jsonschema
import yaml

#: The config schema, package data (``workflow/schemas/config.schema.yaml`` links to it).
SCHEMA_PATH = Path(str(resources.files("hcsflow") / "schemas" / "config.schema.yaml"))
SWEEP_KEYS = ("phi", "restitution", "re_t0", "box_length")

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


def full_schema() -> dict[str, Any]:
    """The schema a config is validated against: the file's, with what the methods add.

    From :data:`hcsflow.backends.BACKENDS`: the names a study's ``method`` may take, and for
    each method a ``criteria.<method>`` section whose ``time_rule`` and ``replicate_rule``
    default to the paper's rule of that method (its backend's criterion).
    """
    from hcsflow.backends import BACKENDS

    root = copy.deepcopy(load_schema())
    study = root["properties"]["studies"]["items"]["properties"]
    study["method"]["enum"] = list(BACKENDS)
    root["properties"]["criteria"]["additionalProperties"] = False
    criteria = root["properties"]["criteria"]["properties"]
    for name in BACKENDS:
        criterion = BACKENDS[name].criterion
        rules = criterion.paper_rules
        criteria[name] = {
            "description": f"{name}: the time and replicate rule (default: the paper's)",
            "type": "object",
            "additionalProperties": False,
            "default": {},
            "properties": {
                "time_rule": {"$ref": "#/$defs/time_rule", "enum": list(criterion.time_rules),
                              "default": rules["time_rule"]},
                "replicate_rule": {"$ref": "#/$defs/replicate_rule",
                                   "default": rules["replicate_rule"]},
            },
        }
    return root


def _resolve(schema: dict[str, Any], root: dict[str, Any]) -> dict[str, Any]:
    """Inline a local ``$ref`` (``#/$defs/...``); sibling keys override the target's."""
    ref = schema.get("$ref")
    if ref is None:
        return schema
    if not ref.startswith("#/"):
        raise ValueError(f"only local $ref is supported in the config schema, got {ref!r}")
    target: Any = root
    for part in ref[2:].split("/"):
        target = target[part]
    merged = dict(_resolve(target, root))
    merged.update({k: v for k, v in schema.items() if k != "$ref"})
    return merged


def _fill_defaults(value: Any, schema: dict[str, Any], root: dict[str, Any]) -> None:
    schema = _resolve(schema, root)
    if isinstance(value, dict) and "properties" in schema:
        for key, sub in schema["properties"].items():
            sub_r = _resolve(sub, root)
            if key not in value and "default" in sub_r:
                value[key] = copy.deepcopy(sub_r["default"])
            if key in value:
                _fill_defaults(value[key], sub_r, root)
    elif isinstance(value, list) and isinstance(schema.get("items"), dict):
        for item in value:
            _fill_defaults(item, schema["items"], root)


def _range_text(schema: dict[str, Any], root: dict[str, Any] | None = None) -> str:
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
            text += f", each {_range_text(_resolve(items, root) if root else items, root)}"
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


def _key_name(path: list[Any], config: dict[str, Any]) -> str:
    parts: list[str] = []
    node: Any = config
    for step in path:
        if isinstance(step, int):
            label = f"[{step}]"
            if isinstance(node, list) and step < len(node) and isinstance(node[step], dict):
                name = node[step].get("name")
                if name is not None and parts and parts[-1] == "studies":
                    label = f"[{step}] (study {name!r})"
            parts.append(label)
        else:
            parts.append(("." if parts else "") + str(step))
        try:
            node = node[step]
        except (KeyError, IndexError, TypeError):
            node = None
    return "".join(parts) or "<top level>"


def _message(err: jsonschema.ValidationError, config: dict[str, Any],
             root: dict[str, Any], prefix: list[Any] | None = None) -> str:
    path = [*(prefix or []), *err.absolute_path]
    key = _key_name(path, config)
    schema = _resolve(err.schema, root) if isinstance(err.schema, dict) else {}
    if err.validator == "additionalProperties":
        allowed = sorted(schema.get("properties", {}))
        extra = [k for k in err.instance if k not in allowed]
        lines = []
        for name in extra:
            full = _key_name([*path, name], config)
            close = difflib.get_close_matches(str(name), allowed, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            lines.append(f"config key {full!r} is not a known key{hint}; allowed keys here: "
                         f"{allowed}")
        return "\n".join(lines)
    if err.validator == "required":
        return f"config key {key!r}: {err.message}"
    return (f"config key {key!r} has value {err.instance!r}, which is not allowed: "
            f"it must be {_finite(err.instance)}{_range_text(schema, root)}")


def _finite(value: Any) -> str:
    """``"finite, "`` for a NaN or infinite number (which no key allows), else nothing."""
    return "finite, " if isinstance(value, float) and not math.isfinite(value) else ""


def _normalise(config: dict[str, Any]) -> dict[str, Any]:
    """Deep copy with scalar sweep values wrapped in one-element lists."""
    cfg = copy.deepcopy(dict(config))
    studies = cfg.get("studies")
    if isinstance(studies, list):
        for study in studies:
            if isinstance(study, dict):
                for key in SWEEP_KEYS:
                    if key in study and not isinstance(study[key], list):
                        study[key] = [study[key]]
    theory = cfg.get("theory")
    if isinstance(theory, dict):
        for key in ("phi", "restitution", "re_t0"):
            if key in theory and not isinstance(theory[key], list):
                theory[key] = [theory[key]]
    return cfg


def prepare_config(config: dict[str, Any], schema: dict[str, Any] | None = None) -> dict[str, Any]:
    """Normalise, validate and fill in defaults; return a new config dict.

    Raises :class:`ConfigError` listing every bad key with its value and allowed range.
    """
    root = full_schema() if schema is None else schema
    cfg = _normalise(config if config is not None else {})
    validator = Validator(root)
    errors = sorted(validator.iter_errors(cfg), key=lambda e: list(map(str, e.absolute_path)))
    if errors:
        msgs = [_message(e, cfg, root) for e in errors]
        raise ConfigError("invalid configuration:\n  " + "\n  ".join(msgs))
    _fill_defaults(cfg, root, root)
    names = [s["name"] for s in cfg["studies"]]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise ConfigError(f"config key 'studies': study names must be unique, repeated: {dupes}")
    _check_seed(cfg["seed"], "seed")
    for idx, study in enumerate(cfg["studies"]):
        study.setdefault("seed", cfg["seed"])
        study.setdefault("rho_star", 1000.0)
        _check_seed(study["seed"], _key_name(["studies", idx, "seed"], cfg))
        _check_unique_labels(study, cfg, idx)
        _check_initial_states(study, cfg, idx)
        _check_settings(study, cfg, root)
        study["criteria"] = _study_criteria(study, cfg, idx)
    return cfg


def _check_seed(seed: int, key: str) -> None:
    """ConfigError unless ``seed`` fits the initial-state files (a signed 64-bit attribute)."""
    from hcsflow.placement import SEED_MAX

    if seed > SEED_MAX:
        raise ConfigError(f"config key {key!r} has value {seed}, which is not allowed: it must "
                          f"be an integer in [0, {SEED_MAX}] (netCDF keeps it as a signed 64-bit "
                          "attribute)")


def _rsa_phi_problem(phi: float) -> str | None:
    """Why random sequential addition cannot make a state at ``phi``, or None."""
    if phi < PHI_RSA_MAX:
        return None
    return (f"a run's phi must be a number in (0, {PHI_RSA_MAX:g}): random sequential addition, "
            f"which makes every method's initial state, does not reliably reach phi >= "
            f"{PHI_RSA_MAX:g} within its attempt budget (it fails from about 0.36 on and jams "
            "near 0.384)")


def _n_particles_problem(phi: float, box_length: float) -> str | None:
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


def _check_initial_states(study: dict[str, Any], cfg: dict[str, Any], idx: int) -> None:
    """ConfigError unless random sequential addition can make the initial state of every case
    of a study: ``phi < PHI_RSA_MAX`` and ``N = round(phi L*^3 / (pi/6))`` particles within
    ``[N_PARTICLES_MIN, N_PARTICLES_MAX]``. Checked here so that the config, not a job, fails."""
    for j, phi in enumerate(study["phi"]):
        problem = _rsa_phi_problem(phi)
        if problem:
            key = _key_name(["studies", idx, "phi", j], cfg)
            raise ConfigError(f"config key {key!r} has value {phi!r}, which is not allowed: "
                              f"{problem}")
        for k, box in enumerate(study["box_length"]):
            problem = _n_particles_problem(phi, box)
            if problem:
                key = _key_name(["studies", idx, "box_length", k], cfg)
                raise ConfigError(f"config key {key!r} has value {box!r}, which is not allowed "
                                  f"with phi[{j}]: {problem}")


def check_initial_state_arguments(phi: float, box_length: float, seed: int | None = None,
                                  labels: tuple[str, str, str] = ("--phi", "--box-length",
                                                                  "--seed")) -> None:
    """ConfigError, naming the option by ``labels``, unless a run's initial state can be made
    at ``phi`` and ``box_length`` (as the config checks every study's) and ``seed`` fits."""
    from hcsflow.placement import SEED_MAX

    problem = _rsa_phi_problem(phi)
    if problem:
        raise ConfigError(f"{labels[0]} = {phi!r} is not allowed: {problem}")
    problem = _n_particles_problem(phi, box_length)
    if problem:
        raise ConfigError(f"{labels[1]} = {box_length!r} is not allowed with {labels[0]} = "
                          f"{phi!r}: {problem}")
    if seed is not None and not 0 <= seed <= SEED_MAX:
        raise ConfigError(f"{labels[2]} = {seed!r} is not allowed: it must be an integer in "
                          f"[0, {SEED_MAX}]")


def _study_criteria(study: dict[str, Any], cfg: dict[str, Any], idx: int) -> dict[str, Any]:
    """The criteria options of a study: the config's ``criteria`` section, its method's rules,
    then the study's own ``criteria`` overrides (``t_end`` defaults to the study's ``t_end``).
    Checked as :class:`hcsflow.criteria.CriteriaOptions` checks them."""
    from hcsflow.criteria import CriteriaOptions

    section = cfg["criteria"]
    merged = {k: v for k, v in section.items() if not isinstance(v, dict)}
    merged.update(section[study["method"]])
    merged["t_end"] = study["t_end"]
    merged.update(study["criteria"])
    try:
        CriteriaOptions(**merged).for_method(study["method"])
    except ValueError as err:
        where = f"config key 'studies[{idx}].criteria' ({study['name']})"
        raise ConfigError(f"{where}: {err}") from None
    return merged


def _check_settings(study: dict[str, Any], cfg: dict[str, Any], root: dict[str, Any]) -> None:
    """Validate a study's per-method ``settings`` against that method's section of the schema,
    then every case of the study with its backend's :meth:`check` (before any job)."""
    from hcsflow.backends import BACKENDS
    from hcsflow.case import RunCase

    section = _resolve(root["properties"][study["method"]], root)
    idx = cfg["studies"].index(study)
    prefix = ["studies", idx, "settings"]
    validator = Validator(section)
    msgs = [_message(e, cfg, root, prefix) for e in validator.iter_errors(study["settings"])]
    if msgs:
        raise ConfigError("invalid configuration:\n  " + "\n  ".join(msgs))
    backend = BACKENDS[study["method"]]
    settings = backend.settings_type.from_mapping(method_settings(cfg, study))
    for case in iter_cases(study):
        try:
            backend.check(RunCase(case.phi, case.restitution, case.re_t0, case.box_length,
                                  case.t_end, case.rho_star, study["seed"]), settings)
        except ConfigError as err:
            raise ConfigError(f"config key 'studies[{idx}]' ({study['name']}): {err}") from None
        except ArithmeticError as err:  # a value too large or small for the backend's arithmetic
            changed = {k: v for k, v in settings.as_dict().items()
                       if v != backend.settings_type().as_dict().get(k)}
            raise ConfigError(
                f"config key 'studies[{idx}]' ({study['name']}): the {study['method']} case "
                f"phi = {case.phi:g}, restitution = {case.restitution:g}, re_t0 = "
                f"{case.re_t0:g}, box_length = {case.box_length:g}, t_end = {case.t_end:g}, "
                f"rho_star = {case.rho_star:g} with the settings that differ from the defaults "
                f"{changed} cannot be checked ({type(err).__name__}: {err}): one of these "
                "values is too large or too small") from None


def method_settings(cfg: dict[str, Any], study: dict[str, Any]) -> dict[str, Any]:
    """A study's numerical settings: its method's section with the study's overrides."""
    return {**cfg[study["method"]], **study.get("settings", {})}


#: Largest CFD-DEM coupling step allowed, as a fraction of a particle's drag relaxation time.
MAX_DRAG_STEP = 0.2


def check_drag_step(phi: float, restitution: float, re_t0: float, rho_star: float,
                    settings: dict[str, Any], where: str = "") -> None:
    """ConfigError unless the CFD-DEM coupling step is at most :data:`MAX_DRAG_STEP` of a
    particle's drag relaxation time (:func:`hcsflow.dem.drag_step_ratio`; the margin of 5
    is for denser spots, whose drag is larger). ``settings``: the ``cfd_dem`` section."""
    from hcsflow.dem import drag_step_ratio

    ratio = drag_step_ratio(
        phi, restitution, re_t0, rho_star, coll_fraction=settings["coll_fraction"],
        thermal_drag=settings["thermal_drag"] == "wylie", k_form=settings["k_form"],
        eps_m=settings["eps_m"])
    if ratio > MAX_DRAG_STEP:
        raise ConfigError(
            f"{where}CFD-DEM at phi = {phi:g}, rho_star = {rho_star:g}, re_t0 = {re_t0:g}: the "
            f"coupling step is {ratio:.3g} of a particle's drag relaxation time, above "
            f"{MAX_DRAG_STEP:g}; the drag is explicit on the particles and would be inaccurate "
            f"or unstable. Raise rho_star or re_t0, or shorten the step (raise cfd_dem."
            f"coll_fraction, in [2, 1000])")


def load_config(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a YAML config file and :func:`prepare_config` it."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"config file {str(p)!r} does not exist")
    try:
        with open(p, encoding="utf-8") as fh:
            raw = yaml.safe_load(fh) or {}
    except (yaml.YAMLError, UnicodeDecodeError) as err:
        raise ConfigError(f"config file {str(p)!r} is not valid YAML: {err}") from None
    if not isinstance(raw, dict):
        raise ConfigError(f"config file {str(p)!r} must hold a mapping at the top level")
    return prepare_config(raw)


def exact_label(value: float) -> str:
    """``value`` for a label or file name, without losing it: ``f"{value:g}"`` (``0.2``,
    ``20``) where that reads back as the same float, else the shortest exact form (``repr``:
    ``0.2000001``). Two values of a sweep never share a label, and a label names its value."""
    short = f"{value:g}"
    return short if float(short) == float(value) else repr(float(value))


def _check_unique_labels(study: dict[str, Any], cfg: dict[str, Any], idx: int) -> None:
    """ConfigError if two values of one swept key are the same number (``20`` and ``20.0``)."""
    for key in ("phi", "restitution", "re_t0", "box_length"):
        values = [float(v) for v in study[key]]
        seen: dict[float, int] = {}
        for j, v in enumerate(values):
            if v in seen:
                name = _key_name(["studies", idx, key, j], cfg)
                raise ConfigError(f"config key {name!r} has value {study[key][j]!r}, the same "
                                  f"number as {key}[{seen[v]}]: each value of a sweep must be "
                                  "different")
            seen[v] = j


@dataclass(frozen=True)
class Case:
    """One point of a study's sweep: a condition at one box size."""

    study: str
    method: str
    phi: float
    restitution: float
    re_t0: float
    box_length: float
    rho_star: float
    t_end: float

    @property
    def condition(self) -> str:
        """Label of the condition (all sizes share it), safe for file names."""
        return (f"phi{exact_label(self.phi)}_e{exact_label(self.restitution)}"
                f"_re{exact_label(self.re_t0)}")

    @property
    def label(self) -> str:
        """Label of the case, safe for file names."""
        return f"{self.condition}_L{exact_label(self.box_length)}"


def iter_cases(study: dict[str, Any]) -> Iterator[Case]:
    """All cases of one (prepared) study, in sweep order phi, restitution, re_t0, box_length."""
    for phi, e, re, box in itertools.product(
        study["phi"], study["restitution"], study["re_t0"], study["box_length"]
    ):
        yield Case(study["name"], study["method"], float(phi), float(e), float(re), float(box),
                   float(study["rho_star"]), float(study["t_end"]))


def check_value(key: str, value: Any, label: str | None = None) -> Any:
    """Check one value against the schema's definition of ``key`` (``phi``, ``restitution``, ...).

    Used by the command line so that it refuses the same values with the same words as the
    config. ``label`` is how the key is named in the message (e.g. ``--phi``).
    """
    root = load_schema()
    defs = root["$defs"]
    if key not in defs:
        raise KeyError(f"no schema definition for {key!r}; known: {sorted(defs)}")
    node = _resolve(defs[key], root)
    for v in value if isinstance(value, list) else [value]:
        _check_node(node, v, label or key)
    return value


def _check_node(node: dict[str, Any], value: Any, label: str) -> None:
    """ConfigError naming ``label`` and the range unless ``value`` fits the schema ``node``."""
    if not Validator(node).is_valid(value):
        raise ConfigError(f"{label} = {value!r} is not allowed: it must be "
                          f"{_finite(value)}{_range_text(node)}")


def section_schema(section: str) -> dict[str, dict[str, Any]]:
    """The schema of each key of a method's settings section (``$ref`` resolved), in order."""
    root = load_schema()
    try:
        props = root["properties"][section]["properties"]
    except KeyError:
        raise KeyError(f"no schema section {section!r}") from None
    return {key: _resolve(node, root) for key, node in props.items()}


def check_setting(section: str, key: str, value: Any, label: str | None = None) -> Any:
    """Check one numerical setting against the schema's ``<section>.<key>`` (e.g. ``dns``,
    ``drift_interval``), so that a command line refuses what the config refuses, in the same
    words. ``label`` names it in the message (e.g. ``--drift-interval``)."""
    root = load_schema()
    try:
        node = root["properties"][section]["properties"][key]
    except KeyError:
        raise KeyError(f"no schema entry {section}.{key}") from None
    _check_node(_resolve(node, root), value, label or f"{section}.{key}")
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
