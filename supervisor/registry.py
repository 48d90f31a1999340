"""The plugin host: loads plugins and merges what they provide by name (eggsample style)."""

from __future__ import annotations

import importlib
import importlib.metadata
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pluggy
from dualtip.supervisor import hookspecs

__all__ = ["PluginError", "Registry", "SetupRequest", "UnknownPlugin", "build_registry"]


class PluginError(Exception):
    """A plugin could not be loaded, or a name was not provided by any plugin."""


class UnknownPlugin(PluginError):
    """A plugin to disable that no entry point or ``--plugin`` module is called."""

    def __init__(self, name: str, known: Iterable[str]):
        self.name = name
        super().__init__(f"cannot disable plugin {name!r}: no such plugin; known: "
                         f"{', '.join(sorted(known)) or 'none'}")


@dataclass(frozen=True, slots=True)
class SetupRequest:
    """What a rig adapter factory is asked to build."""

    sim_path: Path | None
    scene: Any
    seed: int
    argument: str | None = None
    options: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class Provided:
    """One provided factory and the plugin it came from."""

    factory: Callable[..., Any]
    source: str


class Registry:
    """What every plugin provides, by kind and name (one hook ``dualtip_<kind>`` a kind)."""

    KINDS = ("couplings", "detectors", "automations", "phase_groups", "rig_adapters",
             "estimators")

    def __init__(self, manager: pluggy.PluginManager):
        self.manager = manager
        self.provided: dict[str, dict[str, Provided]] = {kind: {} for kind in self.KINDS}
        for kind in self.KINDS:
            self._collect(kind)

    def _collect(self, kind: str) -> None:
        hook = getattr(self.manager.hook, f"dualtip_{kind}")
        table = self.provided[kind]
        for impl in hook.get_hookimpls():
            source = self.manager.get_name(impl.plugin) or repr(impl.plugin)
            for name, factory in (impl.function() or {}).items():
                if name in table:
                    raise PluginError(
                        f"{kind[:-1].replace('_', ' ')} {name!r} is provided twice: "
                        f"by {table[name].source} and by {source}"
                    )
                table[name] = Provided(factory, source)

    def get(self, kind: str, name: str) -> Callable[..., Any]:
        """The factory called ``name``; a clear error lists the names available."""
        table = self.provided[kind]
        if name not in table:
            available = ", ".join(sorted(table)) or "none"
            label = kind[:-1].replace("_", " ")
            raise PluginError(f"unknown {label} {name!r}; available: {available}")
        return table[name].factory

    def names(self, kind: str) -> list[str]:
        return sorted(self.provided[kind])

    def table(self, kind: str) -> dict[str, Any]:
        """Every provided ``name: factory`` of ``kind``."""
        return {name: provided.factory for name, provided in self.provided[kind].items()}


def build_registry(extra_modules: Iterable[str] = (), *, entry_points: bool = True,
                   disable: Iterable[str] = ()) -> Registry:
    """Load the ``dualtip`` entry-point plugins and the modules named by ``--plugin``.

    A plugin named in ``disable`` (an entry-point name such as ``couplings`` or ``sim``, or
    a ``--plugin`` module name) is blocked: none of what it provides is registered, so a
    plugin of one's own may provide the same names instead. Naming no known plugin is an
    error that lists the known ones.
    """
    manager = pluggy.PluginManager(hookspecs.PROJECT)
    manager.add_hookspecs(hookspecs)
    extra_modules, disable = tuple(extra_modules), tuple(disable)
    for name in disable:
        manager.set_blocked(name)
    known = set(extra_modules)
    if entry_points:
        known.update(ep.name for ep in importlib.metadata.entry_points(group=hookspecs.PROJECT))
        manager.load_setuptools_entrypoints(hookspecs.PROJECT)
    unknown = [name for name in disable if name not in known]
    if unknown:
        raise UnknownPlugin(unknown[0], known)
    for name in extra_modules:
        if manager.is_blocked(name):
            continue
        try:
            module = importlib.import_module(name)
        except ImportError as exc:
            raise PluginError(f"cannot load plugin module {name!r}: {exc}") from None
        if manager.is_registered(module):
            continue
        manager.register(module, name=name)
    return Registry(manager)
