"""YAML loading that remembers where every key was written, in bounded time and memory.

Configuration and protocol errors must name the file, the line and the key, so the
loader keeps, for every mapping key and sequence item, the 1-based line it came from.

Every file is checked at the edge before anything reads its values: at most
``MAX_BYTES``, UTF-8 text (not binary), nested at most ``MAX_DEPTH`` levels, at most
``MAX_VALUES`` values once aliases are expanded (a "billion laughs" file is refused before
it is built), no alias inside the collection it names, no key written twice in one mapping.
Each refusal is an ``InputError`` naming the file and the line; a YAML traceback never
escapes.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from yaml.composer import Composer, ComposerError
from yaml.constructor import SafeConstructor
from yaml.events import AliasEvent
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode
from yaml.parser import Parser
from yaml.reader import Reader
from yaml.resolver import Resolver
from yaml.scanner import Scanner

__all__ = [
    "MAX_BYTES",
    "MAX_DEPTH",
    "MAX_VALUES",
    "InputError",
    "InputErrors",
    "LineMap",
    "load_yaml",
    "locate",
    "printable",
]

MAX_BYTES = 256 * 1024
"""Largest input file, bytes: a protocol or a configuration is a few kilobytes."""
MAX_DEPTH = 32
"""Deepest nesting of collections (a protocol needs six levels)."""
MAX_VALUES = 50_000
"""Most values (scalars and collections) in one document, aliases expanded."""

Key = tuple[str | int, ...]
LineMap = dict[Key, int]


def printable(text: str) -> str:
    """``text`` with every character that is not printable escaped (``\\x1e``), so that
    a message written from hostile input stays on one line."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class InputError(Exception):
    """Bad input: the message names the file, the line and the key (each on one line)."""

    def __init__(self, path: str | Path, line: int | None, key: str, message: str):
        self.path, self.line = printable(str(path)), line
        self.key, self.message = printable(key), printable(message)
        path, key, message = self.path, self.key, self.message
        where = f"{self.path}:{line}" if line else self.path
        super().__init__(f"{where}: {key}: {message}" if key else f"{where}: {message}")


class InputErrors(InputError):
    """Several errors at once (``InputError``s, or any error with ``path`` and ``line``
    attributes, such as a plugin's), sorted by file in order of first appearance, then by
    line; ``str()`` gives one line per error."""

    def __init__(self, errors: list[Exception]):
        flat: list[Exception] = []
        for error in errors:
            flat.extend(error.errors if isinstance(error, InputErrors) else [error])
        files = list(dict.fromkeys(getattr(error, "path", None) for error in flat))
        self.errors = sorted(flat, key=lambda e: (files.index(getattr(e, "path", None)),
                                                  getattr(e, "line", None) or 0))
        first = self.errors[0]
        super().__init__(getattr(first, "path", None) or "", getattr(first, "line", None),
                         getattr(first, "key", ""), getattr(first, "message", str(first)))

    def __str__(self) -> str:
        return "\n".join(str(error) for error in self.errors)


class _Refused(ComposerError):
    """A document past the loader's bounds (its message needs no "invalid YAML")."""


class _Bounded(Composer):
    """A composer that refuses deep nesting, self-referencing aliases and documents that
    expand (through aliases) past ``MAX_VALUES`` values, before they are built."""

    def __init__(self):
        super().__init__()
        self._depth = 0
        self._open: set[str] = set()
        self._extent: dict[int, tuple[int, int]] = {}  # id(node) → (values, depth) expanded
        self.twice: dict[int, int] = {}
        """id(key node) → line of that key's first writing, for keys written twice."""

    def compose_node(self, parent, index):
        event = self.peek_event()
        if isinstance(event, AliasEvent):
            if event.anchor in self._open:
                raise _Refused(None, None, f"alias *{event.anchor} lies inside the "
                                    "collection it names (a loop)", event.start_mark)
            return super().compose_node(parent, index)
        if self._depth >= MAX_DEPTH:
            raise _Refused(None, None, f"nested deeper than {MAX_DEPTH} levels",
                                event.start_mark)
        anchor = getattr(event, "anchor", None)
        self._depth += 1
        if anchor is not None:
            self._open.add(anchor)
        try:
            node = super().compose_node(parent, index)
        finally:
            self._depth -= 1
            self._open.discard(anchor)
        self._measure(node)
        return node

    def _measure(self, node: Node) -> None:
        children = _children(node)
        extents = [self._extent[id(child)] for child in children]
        values = 1 + sum(v for v, _ in extents)
        depth = 1 + max((d for _, d in extents), default=0)
        if values > MAX_VALUES:
            raise _Refused(None, None, f"expands to more than {MAX_VALUES} values "
                                "(through aliases?)", node.start_mark)
        if depth > MAX_DEPTH:
            raise _Refused(None, None, f"nested deeper than {MAX_DEPTH} levels once its "
                                "aliases are expanded", node.start_mark)
        self._extent[id(node)] = (values, depth)
        if isinstance(node, MappingNode):
            self._note_keys_written_twice(node)

    def _note_keys_written_twice(self, node: MappingNode) -> None:
        first: dict[Any, int] = {}
        for key_node, _ in node.value:
            if not isinstance(key_node, ScalarNode) or key_node.tag.endswith(":merge"):
                continue
            line = key_node.start_mark.line + 1
            try:
                key = self.construct_object(key_node)
                if key in first:
                    self.twice[id(key_node)] = first[key]
                else:
                    first[key] = line
            except (yaml.YAMLError, TypeError):
                continue


def _children(node: Node) -> list[Node]:
    if isinstance(node, SequenceNode):
        return list(node.value)
    if isinstance(node, MappingNode):
        return [part for pair in node.value for part in pair]
    return []


class _PythonLoader(_Bounded, Reader, Scanner, Parser, SafeConstructor, Resolver):
    """PyYAML's pure-Python parser under the bounded composer and the safe constructor."""

    def __init__(self, text: str):
        Reader.__init__(self, text)
        Scanner.__init__(self)
        Parser.__init__(self)
        _Bounded.__init__(self)
        SafeConstructor.__init__(self)
        Resolver.__init__(self)


if yaml.__with_libyaml__:
    from yaml._yaml import CParser

    class _LibyamlLoader(_Bounded, CParser, SafeConstructor, Resolver):
        """libyaml's parser (≈ 3× faster) under the bounded composer and the safe
        constructor."""

        def __init__(self, text: str):
            CParser.__init__(self, text)
            _Bounded.__init__(self)
            SafeConstructor.__init__(self)
            Resolver.__init__(self)

    _LineLoader: type = _LibyamlLoader
else:  # pragma: no cover - PyYAML built without libyaml
    _LineLoader = _PythonLoader


def _line_of(raw: bytes, offset: int) -> int:
    return raw.count(b"\n", 0, offset) + 1


def _read_text(path: Path) -> str:
    """The file's text: at most ``MAX_BYTES`` of UTF-8 without NUL bytes."""
    try:
        with path.open("rb") as file:
            raw = file.read(MAX_BYTES + 1)
    except OSError as exc:
        raise InputError(path, None, "", f"cannot read file ({exc.strerror})") from None
    if len(raw) > MAX_BYTES:
        raise InputError(path, _line_of(raw, MAX_BYTES), "",
                         f"file is larger than {MAX_BYTES // 1024} KiB; a protocol or a "
                         "configuration is a few kilobytes")
    if b"\0" in raw:
        raise InputError(path, _line_of(raw, raw.index(b"\0")), "",
                         "a binary file (NUL byte), not YAML text")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(path, _line_of(raw, exc.start), "",
                         f"not UTF-8 text (byte 0x{raw[exc.start]:02x})") from None


def _compose(path: Path, text: str) -> tuple[Any, Node | None]:
    """The loader (to be disposed of) and the document's node graph, within the bounds."""
    loader = None
    try:
        loader = _LineLoader(text)  # the pure-Python reader checks the characters here
        return loader, loader.get_single_node()
    except yaml.YAMLError as exc:
        if loader is not None:
            loader.dispose()
        raise _yaml_error(path, text, exc) from None


def _yaml_error(path: Path, text: str, exc: yaml.YAMLError) -> InputError:
    if isinstance(exc, yaml.MarkedYAMLError):
        mark = exc.problem_mark or exc.context_mark
        prefix = "" if isinstance(exc, _Refused) else "invalid YAML: "
        return InputError(path, mark.line + 1 if mark else 1, "", f"{prefix}{exc.problem}")
    if isinstance(exc, yaml.reader.ReaderError):
        return InputError(path, text.count("\n", 0, exc.position) + 1, "",
                          f"invalid YAML: {exc.reason}")
    return InputError(path, 1, "", f"invalid YAML: {exc}")


def _walk(node: Node, path: Key, lines: LineMap, file: Path, twice: dict[int, int],
          errors: list[InputError]) -> None:
    """Record the line of every key path under ``node``; report the keys in ``twice``."""
    lines.setdefault(path, node.start_mark.line + 1)
    if isinstance(node, MappingNode):
        for key_node, value_node in node.value:
            key = (*path, str(key_node.value))
            lines[key] = key_node.start_mark.line + 1
            first = twice.pop(id(key_node), None)
            if first is not None:
                errors.append(InputError(file, lines[key], ".".join(map(str, key)),
                                         f"duplicate key: first written on line {first}"))
            _walk(value_node, key, lines, file, twice, errors)
    elif isinstance(node, SequenceNode):
        for index, item in enumerate(node.value):
            _walk(item, (*path, index), lines, file, twice, errors)


_PARSED: dict[tuple[str, str], tuple[Any, LineMap]] = {}
"""The documents parsed last, by (path, text): a bench's trials and a validation campaign
read the same rig.yaml and sim.yaml again and again (the pure-Python parse is most of a
load)."""
_PARSED_MAX = 64


def load_yaml(path: str | Path) -> tuple[Any, LineMap]:
    """Read a YAML document; return its data and the line of every key path.

    Raises ``InputError`` (never a YAML traceback) for a missing, oversized, binary or
    non-UTF-8 file, bad syntax, or a document past the loader's bounds; ``InputErrors``
    for keys written twice (each, with the line of its first writing).

    The file is read every time; a text read before at the same path is not parsed again
    (the caller gets its own copy of the data, which it may change).
    """
    path = Path(path)
    text = _read_text(path)
    key = (str(path), text)
    parsed = _PARSED.get(key)
    if parsed is None:
        parsed = _parse(path, text)
        if len(_PARSED) >= _PARSED_MAX:
            del _PARSED[next(iter(_PARSED))]
        _PARSED[key] = parsed
    data, lines = parsed
    return copy.deepcopy(data), dict(lines)


def _parse(path: Path, text: str) -> tuple[Any, LineMap]:
    loader, node = _compose(path, text)
    try:
        lines: LineMap = {}
        if node is None:
            return None, lines
        duplicates: list[InputError] = []
        _walk(node, (), lines, path, loader.twice, duplicates)
        if duplicates:
            raise InputErrors(duplicates)
        try:
            data = loader.construct_document(node)
        except yaml.YAMLError as exc:
            raise _yaml_error(path, "", exc) from None
        return data, lines
    finally:
        loader.dispose()


@dataclass(frozen=True, slots=True)
class Located:
    """A key path and the line it (or its closest written parent) stands on."""

    key: str
    line: int


def locate(loc: Key, lines: LineMap) -> Located:
    """Dotted key for a pydantic error location, with the line of its nearest known part
    (line 1 in an empty document)."""
    parts = tuple(p for p in loc if not (isinstance(p, str) and p.startswith("function-")))
    key = ".".join(str(p) for p in parts)
    for end in range(len(parts), -1, -1):
        line = lines.get(parts[:end])
        if line is not None:
            return Located(key, line)
    return Located(key, 1)  # an empty document: its top
