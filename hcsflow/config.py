"""Study configuration: loading, defaults and validation against the JSON schema.

The schema (:mod:`hcsflow.schema`, package data linked from ``workflow/schemas/``) gives every
key a description, type, range and default. :func:`load_config` and :func:`prepare_config`
refuse a bad value with a :class:`~hcsflow.schema.ConfigError` that names the key, the value
and the allowed range, so that both ``snakemake`` (dry runs included) and ``hcsflow`` stop
before any job starts. Every case of every study is checked by its method's backend
(:data:`hcsflow.backends.BACKENDS`) and its criteria by :class:`hcsflow.criteria.
CriteriaOptions`; this module sits above both, and neither imports it.
"""

from __future__ import annotations

import copy
import difflib
import itertools
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jsonschema
import yaml

from hcsflow.backends import BACKENDS
from hcsflow.case import RunCase
from hcsflow.criteria.options import CriteriaOptions
from hcsflow.placement import SEED_MAX
from hcsflow.schema import (
    CASE_ARGUMENTS,
    N_PARTICLES_MAX,
    N_PARTICLES_MIN,
    PHI_RSA_MAX,
    SCHEMA_PATH,
    ConfigError,
    Validator,
    check_case_arguments,
    check_initial_state_arguments,
    check_setting,
    check_value,
    finite_text,
    load_schema,
    n_particles_problem,
    range_text,
    resolve,
    rsa_phi_problem,
    section_schema,
)

#: What other modules and scripts take from here (the checks live in :mod:`hcsflow.schema`).
__all__ = [
    "CASE_ARGUMENTS", "N_PARTICLES_MAX", "N_PARTICLES_MIN", "PHI_RSA_MAX", "SCHEMA_PATH",
    "SWEEP_KEYS", "Case", "ConfigError", "check_case_arguments", "check_initial_state_arguments",
    "check_setting", "check_value", "exact_label", "full_schema", "iter_cases", "load_config",
    "load_schema", "method_settings", "prepare_config", "section_schema",
]

SWEEP_KEYS = ("phi", "restitution", "re_t0", "box_length")


def full_schema() -> dict[str, Any]:
    """The schema a config is validated against: the file's, with what the methods add.

    From :data:`hcsflow.backends.BACKENDS`: the names a study's ``method`` may take, and for
    each method a ``criteria.<method>`` section whose ``time_rule`` and ``replicate_rule``
    default to the paper's rule of that method (its backend's criterion).
    """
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


def _fill_defaults(value: Any, schema: dict[str, Any], root: dict[str, Any]) -> None:
    schema = resolve(schema, root)
    if isinstance(value, dict) and "properties" in schema:
        for key, sub in schema["properties"].items():
            sub_r = resolve(sub, root)
            if key not in value and "default" in sub_r:
                value[key] = copy.deepcopy(sub_r["default"])
            if key in value:
                _fill_defaults(value[key], sub_r, root)
    elif isinstance(value, list) and isinstance(schema.get("items"), dict):
        for item in value:
            _fill_defaults(item, schema["items"], root)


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
    schema = resolve(err.schema, root) if isinstance(err.schema, dict) else {}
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
            f"it must be {finite_text(err.instance)}{range_text(schema, root)}"
            f"{_yaml_number_hint(err.instance)}")


def _yaml_number_hint(value: Any) -> str:
    """A hint for a number that YAML 1.1 read as a string (``1.0e12`` needs a sign: ``1.0e+12``)."""
    if not isinstance(value, str):
        return ""
    try:
        float(value)
    except ValueError:
        return ""
    return (f" (YAML read {value!r} as text: write an exponent with its sign, e.g. 1.0e+12, "
            "or unquoted digits)")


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
    if seed > SEED_MAX:
        raise ConfigError(f"config key {key!r} has value {seed}, which is not allowed: it must "
                          f"be an integer in [0, {SEED_MAX}] (netCDF keeps it as a signed 64-bit "
                          "attribute)")


def _check_initial_states(study: dict[str, Any], cfg: dict[str, Any], idx: int) -> None:
    """ConfigError unless random sequential addition can make the initial state of every case
    of a study: ``phi < PHI_RSA_MAX`` and ``N = round(phi L*^3 / (pi/6))`` particles within
    ``[N_PARTICLES_MIN, N_PARTICLES_MAX]``. Checked here so that the config, not a job, fails."""
    for j, phi in enumerate(study["phi"]):
        problem = rsa_phi_problem(phi)
        if problem:
            key = _key_name(["studies", idx, "phi", j], cfg)
            raise ConfigError(f"config key {key!r} has value {phi!r}, which is not allowed: "
                              f"{problem}")
        for k, box in enumerate(study["box_length"]):
            problem = n_particles_problem(phi, box)
            if problem:
                key = _key_name(["studies", idx, "box_length", k], cfg)
                raise ConfigError(f"config key {key!r} has value {box!r}, which is not allowed "
                                  f"with phi[{j}]: {problem}")


def _study_criteria(study: dict[str, Any], cfg: dict[str, Any], idx: int) -> dict[str, Any]:
    """The criteria options of a study: the config's ``criteria`` section, its method's rules,
    then the study's own ``criteria`` overrides (``t_end`` defaults to the study's ``t_end``).
    Checked as :class:`hcsflow.criteria.CriteriaOptions` checks them."""
    section = cfg["criteria"]
    merged = {k: v for k, v in section.items() if not isinstance(v, dict)}
    merged.update(section[study["method"]])
    merged["t_end"] = study["t_end"]
    merged.update(study["criteria"])
    try:
        CriteriaOptions(**merged).for_method(study["method"],
                                             BACKENDS[study["method"]].criterion)
    except ValueError as err:
        where = f"config key 'studies[{idx}].criteria' ({study['name']})"
        raise ConfigError(f"{where}: {err}") from None
    return merged


def _check_settings(study: dict[str, Any], cfg: dict[str, Any], root: dict[str, Any]) -> None:
    """Validate a study's per-method ``settings`` against that method's section of the schema,
    then every case of the study with its backend's :meth:`check` (before any job)."""
    section = resolve(root["properties"][study["method"]], root)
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

    def run_stem(self, replicate: int) -> str:
        """``runs/<method>/<study>/<case>/rep<k>``: where the workflow puts replicate ``k``'s
        run file under ``results/``, its log under ``logs/`` and its timing under
        ``benchmarks/`` (with ``.nc``, ``.log``, ``.tsv``)."""
        return f"runs/{self.method}/{self.study}/{self.label}/rep{replicate}"


def iter_cases(study: dict[str, Any]) -> Iterator[Case]:
    """All cases of one (prepared) study, in sweep order phi, restitution, re_t0, box_length."""
    for phi, e, re, box in itertools.product(
        study["phi"], study["restitution"], study["re_t0"], study["box_length"]
    ):
        yield Case(study["name"], study["method"], float(phi), float(e), float(re), float(box),
                   float(study["rho_star"]), float(study["t_end"]))


