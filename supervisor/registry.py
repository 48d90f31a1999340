"""The plugin host: loads plugins and merges what they provide by name (eggsample style)."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pluggy

from . import hookspecs

__all__ = ["PluginError", "Registry", "SetupRequest", "build_registry"]


class PluginError(Exception):
    """A plugin could not be loaded, or a name was not provided by any plugin."""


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
    """Named couplings, rig adapters and estimators, merged from every plugin."""

    KINDS = ("couplings", "rig_adapters", "estimators")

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


BUILTIN_PLUGINS = {
    "couplings": "plugins.couplings",
    "estimators": "plugins.estimators",
    "sim": "plugins.sim",
}
"""The built-ins ``pyproject.toml`` declares in the ``dualtip`` entry-point group. They are
loaded through the entry points; one missing there (an editable install whose metadata
predates the entry point) is registered from here under the same name."""


def build_registry(extra_modules: Iterable[str] = (), *, entry_points: bool = True) -> Registry:
    """Load the ``dualtip`` entry-point plugins and the modules named by ``--plugin``."""
    manager = pluggy.PluginManager(hookspecs.PROJECT)
    manager.add_hookspecs(hookspecs)
    if entry_points:
        manager.load_setuptools_entrypoints(hookspecs.PROJECT)
        for name, module in BUILTIN_PLUGINS.items():
            if manager.get_plugin(name) is None and not manager.is_blocked(name):
                manager.register(importlib.import_module(module), name=name)
    for name in extra_modules:
        try:
            module = importlib.import_module(name)
        except ImportError as exc:
            raise PluginError(f"cannot load plugin module {name!r}: {exc}") from None
        if manager.is_registered(module):
            continue
        manager.register(module, name=name)
    return Registry(manager)
