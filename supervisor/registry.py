"""The plugin host: loads plugins and merges what they provide by name (eggsample style).

Everything a plugin module does wrong at load time is a ``PluginError`` naming the plugin,
the hook and, where known, the file and line: a module that cannot be found or raises
while it is imported (anything, ``SystemExit`` included), a ``dualtip_*`` function that is
no hook of ``dualtip.supervisor.hookspecs`` (with the closest hook name) or is not marked
``@hookimpl``, a module given by ``--plugin`` or a protocol that provides no hook at all,
a providing hook that raises or returns anything but a mapping of names to factories.
"""

from __future__ import annotations

import difflib
import importlib
import importlib.metadata
import importlib.util
import inspect
import sys
import traceback
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any

import pluggy
from dualtip.supervisor import hookspecs
from dualtip.supervisor.inputs.yaml_lines import printable

__all__ = [
    "PluginError",
    "Registry",
    "SetupRequest",
    "UnknownPlugin",
    "build_registry",
    "describe",
    "is_plugin_file",
    "shown",
    "source_of",
]

HOOKS = tuple(name for name in dir(hookspecs) if name.startswith(f"{hookspecs.PROJECT}_"))
"""Every hook a plugin may implement."""


class PluginError(Exception):
    """A plugin could not be loaded, or a name was not provided by any plugin.

    ``path`` and ``line`` locate the plugin's code when known; ``str()`` then starts with
    ``path:line:``.
    """

    def __init__(self, message: str, *, path: str | None = None, line: int | None = None):
        self.message, self.path, self.line = printable(message), path, line
        where = f"{path}:{line}: " if path and line else f"{path}: " if path else ""
        super().__init__(printable(f"{where}{message}"))


def describe(exc: BaseException) -> str:
    """``TypeName: message`` of an exception on one line, even one whose ``__str__``
    raises."""
    try:
        text = str(exc)
    except Exception:  # a plugin's exception may fail to print itself
        text = "(its message cannot be printed)"
    name, text = type(exc).__name__, " ".join(text.split())
    return f"{name}: {text}" if text else name


def shown(value: Any) -> str:
    """``repr(value)``, shortened to 60 characters, or its type when it cannot be printed."""
    try:
        text = repr(value)
    except Exception:  # a plugin's object may fail to print itself
        return f"a {type(value).__name__}"
    return text if len(text) <= 60 else f"{text[:57]}..."


def source_of(obj: Any) -> tuple[str | None, int | None]:
    """File and first line of a function, a class (its ``__init__`` or ``__call__``) or a
    callable object; ``(None, None)`` when unknown."""
    target = inspect.unwrap(obj) if callable(obj) else obj
    if inspect.isclass(target):
        target = next((getattr(target, n) for n in ("__init__", "__call__")
                       if inspect.isfunction(getattr(target, n, None))), target)
    elif not (inspect.isfunction(target) or inspect.ismethod(target)) and callable(target):
        target = type(target).__call__
    code = getattr(getattr(target, "__func__", target), "__code__", None)
    if code is None:
        return None, None
    return code.co_filename, code.co_firstlineno


def _raised_in(exc: BaseException, module_file: str | None) -> tuple[str | None, int | None]:
    """Where in ``module_file`` (else in the innermost frame) ``exc`` was raised."""
    frames = traceback.extract_tb(exc.__traceback__)
    own = [f for f in frames if module_file and f.filename == module_file]
    frame = (own or frames or [None])[-1]
    return (frame.filename, frame.lineno) if frame else (None, None)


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
    """One provided factory, the plugin it came from and where that plugin's hook is
    written (file, line; None when unknown)."""

    factory: Callable[..., Any]
    source: str
    hook_at: tuple[str | None, int | None] = (None, None)


class Registry:
    """What every plugin provides, by kind and name (one hook ``dualtip_<kind>`` a kind)."""

    KINDS = ("couplings", "detectors", "automations", "phase_groups", "rig_adapters",
             "estimators")

    def __init__(self, manager: pluggy.PluginManager, imported: Iterable[str] = ()):
        self.manager = manager
        self.imported = tuple(imported)
        """Plugin modules imported from ``--plugin`` or a protocol's ``plugins``."""
        self.provided: dict[str, dict[str, Provided]] = {kind: {} for kind in self.KINDS}
        for kind in self.KINDS:
            self._collect(kind)

    def _collect(self, kind: str) -> None:
        hook_name = f"{hookspecs.PROJECT}_{kind}"
        table = self.provided[kind]
        for impl in getattr(self.manager.hook, hook_name).get_hookimpls():
            source = self.manager.get_name(impl.plugin) or repr(impl.plugin)
            path, line = source_of(impl.function)
            located = {"path": path, "line": line}
            try:
                result = impl.function()
            except (Exception, SystemExit) as exc:
                path, line = _raised_in(exc, path)
                raise PluginError(f"plugin {source!r}: {hook_name} raised {describe(exc)}",
                                  path=path, line=line) from None
            if result is None:
                continue
            if not isinstance(result, Mapping):
                raise PluginError(f"plugin {source!r}: {hook_name} returned a "
                                  f"{type(result).__name__}, not a mapping of names to "
                                  "factories", **located)
            for name, factory in result.items():
                self._check_entry(kind, hook_name, source, name, factory, located)
                if name in table:
                    raise PluginError(
                        f"{kind[:-1].replace('_', ' ')} {name!r} is provided twice: "
                        f"by {table[name].source} and by {source}", **located)
                table[name] = Provided(factory, source, (located["path"], located["line"]))

    @staticmethod
    def _check_entry(kind: str, hook_name: str, source: str, name: Any, factory: Any,
                     located: dict) -> None:
        if not isinstance(name, str) or not name:
            raise PluginError(f"plugin {source!r}: {hook_name} gave the name {shown(name)}: names "
                              "are non-empty texts", **located)
        if kind != "phase_groups" and not callable(factory):
            raise PluginError(f"plugin {source!r}: {hook_name} gave {name!r} a "
                              f"{type(factory).__name__}, not a factory (a callable)",
                              **located)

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

    def observe(self, hook_name: str, **kwargs: Any) -> list[str]:
        """Call every implementation of the observer hook ``hook_name``.

        An observer only watches: one that raises (anything but ``KeyboardInterrupt``) does
        not stop the run. Its plugin is unregistered (it observes nothing more) and the
        failure is returned, and written to stderr, as one line naming the plugin and the
        hook.
        """
        hook = getattr(self.manager.hook, hook_name)
        failures = []
        for impl in reversed(hook.get_hookimpls()):
            try:
                impl.function(**{arg: kwargs[arg] for arg in impl.argnames})
            except (Exception, SystemExit) as exc:
                source = self.manager.get_name(impl.plugin) or repr(impl.plugin)
                failure = (f"plugin {source!r}: {hook_name} raised {describe(exc)}; "
                           "its observers are dropped")
                self.manager.unregister(impl.plugin)
                print(f"dualtip: warning: {failure}", file=sys.stderr)
                failures.append(failure)
        return failures


def is_plugin_file(entry: str) -> bool:
    """True when a plugin entry (``--plugin``, a protocol's ``plugins``) names a ``.py``
    file rather than a module."""
    return entry.endswith(".py") or "/" in entry


def _import_file(path: Path) -> ModuleType:
    """Import the plugin file ``path`` as a module named after it (once per file)."""
    path = path.resolve()
    if not path.is_file():
        raise PluginError(f"cannot load plugin file {str(path)!r}: no such file")
    name = f"dualtip_plugin_{path.stem}"
    loaded = sys.modules.get(name)
    if loaded is not None and getattr(loaded, "__file__", None) == str(path):
        return loaded
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise PluginError(f"cannot load plugin file {str(path)!r}: not a Python module")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


def _import(name: str) -> ModuleType:
    """Import the plugin module ``name`` (a dotted name, or a path to a ``.py`` file)."""
    is_file = is_plugin_file(name)
    try:
        return _import_file(Path(name)) if is_file else importlib.import_module(name)
    except PluginError:
        raise
    except ImportError as exc:
        path, line = _raised_in(exc, str(Path(name).resolve()) if is_file else None)
        raise PluginError(f"cannot load plugin module {name!r}: {describe(exc)}",
                          path=path if is_file else None, line=line) from None
    except (Exception, SystemExit) as exc:
        path, line = _raised_in(exc, str(Path(name).resolve()) if is_file else None)
        raise PluginError(f"cannot load plugin module {name!r}: importing it raised "
                          f"{describe(exc)}", path=path, line=line) from None


def _load_entry_point(ep: importlib.metadata.EntryPoint) -> Any:
    try:
        return ep.load()
    except (Exception, SystemExit) as exc:
        path, line = _raised_in(exc, None)
        raise PluginError(f"cannot load plugin {ep.name!r} (entry point {ep.value} of the "
                          f"group {hookspecs.PROJECT!r}): {describe(exc)}",
                          path=path, line=line) from None


def _check_hook_names(module: Any, name: str) -> None:
    """Every ``dualtip_*`` function of ``module`` is a hook, marked ``@hookimpl``."""
    marker = f"{hookspecs.PROJECT}_impl"
    for attribute in dir(module):
        value = getattr(module, attribute, None)
        if not attribute.startswith(f"{hookspecs.PROJECT}_") or not callable(value):
            continue
        path, line = source_of(value)
        if attribute not in HOOKS:
            close = difflib.get_close_matches(attribute, HOOKS, n=1)
            hint = f"; did you mean {close[0]}?" if close else f"; hooks: {', '.join(HOOKS)}"
            raise PluginError(f"plugin {name!r}: {attribute} is no dualtip hook{hint}",
                              path=path, line=line)
        if not hasattr(value, marker):
            raise PluginError(f"plugin {name!r}: {attribute} is not marked @hookimpl "
                              "(dualtip.supervisor.hookspecs.hookimpl), so it would never be "
                              "called", path=path, line=line)


def _register(manager: pluggy.PluginManager, module: ModuleType, name: str) -> None:
    _check_hook_names(module, name)
    try:
        manager.register(module, name=name)
    except pluggy.PluginValidationError as exc:
        raise PluginError(f"plugin {name!r}: {describe(exc)}",
                          path=getattr(module, "__file__", None), line=1) from None
    except ValueError as exc:  # the same name or module registered twice
        raise PluginError(f"plugin {name!r}: {exc}") from None
    if not manager.get_hookcallers(module):
        raise PluginError(f"plugin module {name!r} provides no dualtip hook (hooks: "
                          f"{', '.join(HOOKS)})", path=getattr(module, "__file__", None), line=1)


def build_registry(extra_modules: Iterable[str] = (), *, entry_points: bool = True,
                   disable: Iterable[str] = ()) -> Registry:
    """Load the ``dualtip`` entry-point plugins and the modules named by ``--plugin`` (a
    dotted module name or a ``.py`` file's path).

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
        found = importlib.metadata.entry_points(group=hookspecs.PROJECT)
        known.update(ep.name for ep in found)
        for ep in found:
            if not manager.is_blocked(ep.name):
                _check_hook_names(_load_entry_point(ep), ep.name)
        manager.load_setuptools_entrypoints(hookspecs.PROJECT)
    unknown = [name for name in disable if name not in known]
    if unknown:
        raise UnknownPlugin(unknown[0], known)
    imported = []
    for name in extra_modules:
        if manager.is_blocked(name):
            continue
        module = _import(name)
        imported.append(name)
        if not manager.is_registered(module):
            _register(manager, module, name)
    return Registry(manager, imported)
