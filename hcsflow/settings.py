"""A method's numerical settings, as a frozen dataclass built from its section of the schema.

The config schema (``hcsflow/schemas/config.schema.yaml``) gives every setting of a method's
section (``dns:``, ``cfd_dem:``, ``tfm:``) its type, range, default and description, once.
:func:`settings_type` turns that section into a dataclass, so that a backend, its command line
and the config all take their defaults and ranges from the same place: a value outside its range
raises :class:`hcsflow.config.ConfigError` naming ``<section>.<key>`` and the range. Numbers are
stored as ``float``, integers as ``int``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from hcsflow.schema import ConfigError, check_setting, section_schema

_PY_TYPES: dict[str, type] = {"number": float, "integer": int, "boolean": bool, "string": str}


class SchemaSettings:
    """Base of the settings types of :func:`settings_type` (``SECTION`` names the section)."""

    SECTION: str = ""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            if f.type == "float" and isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
                object.__setattr__(self, f.name, value)
            check_setting(self.SECTION, f.name, value, f"{self.SECTION}.{f.name}")
        self.check()

    def check(self) -> None:
        """Checks that involve several settings (raise ConfigError); none by default."""

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any] | None) -> SchemaSettings:
        """Settings from a (partial) config section; unknown keys are refused by name."""
        values = dict(values or {})
        known = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
        unknown = sorted(set(values) - known)
        if unknown:
            raise ConfigError(f"{cls.SECTION}: unknown setting(s) {unknown}; known: "
                              f"{sorted(known)}")
        return cls(**values)

    @classmethod
    def restore(cls, values: Mapping[str, Any]) -> SchemaSettings:
        """Settings this program wrote itself (a worker's run spec), not checked again: they
        were checked where they were made."""
        obj = object.__new__(cls)
        for f in dataclasses.fields(cls):  # type: ignore[arg-type]
            object.__setattr__(obj, f.name, values.get(f.name, f.default))
        return obj

    def as_dict(self) -> dict[str, Any]:
        """Every setting by name (what the run records in its attributes)."""
        return dataclasses.asdict(self)  # type: ignore[call-overload]

    def replace(self, **changes: Any) -> SchemaSettings:
        """A copy with ``changes`` applied (checked again)."""
        return dataclasses.replace(self, **changes)  # type: ignore[type-var]


def settings_type(section: str, name: str, doc: str,
                  base: type[SchemaSettings] = SchemaSettings) -> type:
    """A frozen dataclass ``name`` with one field per key of the schema's ``section``.

    Each field has the schema's default; its Python type follows the schema type (``number`` ->
    float, ``integer`` -> int, ``boolean`` -> bool, ``string`` -> str). ``base`` may add
    methods (a subclass of :class:`SchemaSettings`, e.g. with a ``check``).
    """
    props = section_schema(section)
    fields = []
    for key, node in props.items():
        if "default" not in node:
            raise ValueError(f"schema {section}.{key} has no default")
        py = _PY_TYPES[node["type"]]
        fields.append((key, py.__name__, dataclasses.field(default=node["default"])))
    cls = dataclasses.make_dataclass(name, fields, bases=(base,), frozen=True,
                                     namespace={"SECTION": section, "__doc__": doc})
    return cls
