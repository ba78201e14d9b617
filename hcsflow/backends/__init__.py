"""Simulation methods of the gas-solid HCS, one :class:`~hcsflow.backends.base.Backend` each.

:data:`BACKENDS` is the one list of methods; everything else (command line, config schema's
method names, run-output contract, criteria) reads it. Each entry names the module whose
``BACKEND`` attribute implements the protocol; a module is imported when its backend is first
used, so listing the names costs nothing.

- ``dns``: particle-resolved lattice-Boltzmann DNS (:mod:`hcsflow.backends.dns.backend`);
- ``cfd_dem``: LIGGGHTS soft spheres coupled to a periodic gas
  (:mod:`hcsflow.backends.cfd_dem.backend`);
- ``tfm``: kinetic-theory two-fluid model (:mod:`hcsflow.backends.tfm.backend`).

The registry imports only the protocol (:mod:`.base`); a backend's package ``__init__`` imports
nothing, so importing one module of a backend does not load the others.
"""

from __future__ import annotations

import contextlib
import importlib
from collections.abc import Iterator, Mapping

from hcsflow.backends.base import Backend


class Registry(Mapping[str, "Backend"]):
    """Method name -> backend, importing a backend's module on first use."""

    def __init__(self, modules: Mapping[str, str]) -> None:
        self._modules = dict(modules)
        self._loaded: dict[str, Backend] = {}

    def __getitem__(self, name: str) -> Backend:
        if name not in self._modules and name not in self._loaded:
            raise KeyError(f"method {name!r} is not one of {list(self)}")
        if name not in self._loaded:
            backend = importlib.import_module(self._modules[name]).BACKEND
            if backend.name != name:
                raise RuntimeError(f"{self._modules[name]}.BACKEND is named {backend.name!r}, "
                                   f"registered as {name!r}")
            self._loaded[name] = backend
        return self._loaded[name]

    def __iter__(self) -> Iterator[str]:
        return iter([*self._modules, *(n for n in self._loaded if n not in self._modules)])

    def __len__(self) -> int:
        return len(set(self._modules) | set(self._loaded))

    @contextlib.contextmanager
    def added(self, backend: Backend) -> Iterator[Backend]:
        """Register ``backend`` (an object, not a module) for the duration of a ``with``."""
        if backend.name in self:
            raise ValueError(f"method {backend.name!r} is registered already")
        self._loaded[backend.name] = backend
        try:
            yield backend
        finally:
            del self._loaded[backend.name]


#: The methods: name -> module holding its ``BACKEND``. The only list of methods.
BACKENDS = Registry({
    "dns": "hcsflow.backends.dns.backend",
    "cfd_dem": "hcsflow.backends.cfd_dem.backend",
    "tfm": "hcsflow.backends.tfm.backend",
})


def cli_name(name: str) -> str:
    """A method's name on the command line (``cfd_dem`` -> ``cfd-dem``)."""
    return name.replace("_", "-")
