"""YAML loading that remembers where every key was written.

Configuration and protocol errors must name the file, the line and the key, so the
loader keeps, for every mapping key and sequence item, the 1-based line it came from.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

__all__ = ["InputError", "LineMap", "load_yaml", "locate"]

Key = tuple[str | int, ...]
LineMap = dict[Key, int]


class InputError(Exception):
    """Bad input: the message names the file, the line and the key."""

    def __init__(self, path: str | Path, line: int | None, key: str, message: str):
        self.path, self.line, self.key, self.message = str(path), line, key, message
        where = f"{self.path}:{line}" if line else self.path
        super().__init__(f"{where}: {key}: {message}" if key else f"{where}: {message}")


class _LineLoader(yaml.SafeLoader):
    """SafeLoader that records the line of each node into ``self.lines``."""


def _walk(node: yaml.Node, path: Key, lines: LineMap) -> None:
    lines.setdefault(path, node.start_mark.line + 1)
    if isinstance(node, yaml.MappingNode):
        for key_node, value_node in node.value:
            key = (*path, str(key_node.value))
            lines[key] = key_node.start_mark.line + 1
            _walk(value_node, key, lines)
    elif isinstance(node, yaml.SequenceNode):
        for index, item in enumerate(node.value):
            _walk(item, (*path, index), lines)


def load_yaml(path: str | Path) -> tuple[Any, LineMap]:
    """Read a YAML document; return its data and the line of every key path.

    Raises ``InputError`` (never a YAML traceback) for a missing file or bad syntax.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(path, None, "", f"cannot read file ({exc.strerror})") from None
    try:
        loader = _LineLoader(text)
        try:
            node = loader.get_single_node()
            data = loader.construct_document(node) if node is not None else None
        finally:
            loader.dispose()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark else None
        raise InputError(path, line, "", f"invalid YAML: {exc.problem}") from None
    except yaml.YAMLError as exc:
        raise InputError(path, None, "", f"invalid YAML: {exc}") from None
    lines: LineMap = {}
    if node is not None:
        _walk(node, (), lines)
    return data, lines


@dataclass(frozen=True, slots=True)
class Located:
    """A key path and the line it (or its closest written parent) stands on."""

    key: str
    line: int | None


def locate(loc: Key, lines: LineMap) -> Located:
    """Dotted key for a pydantic error location, with the line of its nearest known part."""
    parts = tuple(p for p in loc if not (isinstance(p, str) and p.startswith("function-")))
    key = ".".join(str(p) for p in parts)
    for end in range(len(parts), -1, -1):
        line = lines.get(parts[:end])
        if line is not None:
            return Located(key, line)
    return Located(key, None)
