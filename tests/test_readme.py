"""The README's command table stays accurate: each row names a command the CLI has and
exactly the options its parser takes (``step``'s row points at ``run``'s)."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest
from dualtip.supervisor.cli.main import build_parser

ROOT = Path(__file__).resolve().parents[1]
ROWS = [line for line in (ROOT / "README.md").read_text().splitlines()
        if line.startswith("| `dualtip ")]


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def _commands() -> dict[str, argparse.ArgumentParser]:
    commands = _subparsers(build_parser())
    bench = commands.pop("bench")
    commands.update({f"bench {name}": sub for name, sub in _subparsers(bench).items()})
    return commands


def _options(parser: argparse.ArgumentParser) -> list[tuple[str, ...]]:
    """Each option's spellings (``-o``, ``--output``), help left out."""
    return [tuple(a.option_strings) for a in parser._actions
            if a.option_strings and a.dest != "help"]


def _row(command: str) -> str:
    return next(row for row in ROWS if row.startswith(f"| `dualtip {command} "))


def test_every_command_has_one_row():
    named = sorted(re.match(r"\| `dualtip (bench \w+|\w+)", row).group(1) for row in ROWS)
    assert named == sorted(_commands())


@pytest.mark.parametrize("command", sorted(_commands()))
def test_a_row_names_exactly_the_commands_options(command):
    parser = _commands()[command]
    usage = _row("run" if command == "step" else command).split("` |", 1)[0]
    written = set(re.findall(r"(?<![\w-])(--[\w-]+|-[a-z])\b", usage))
    if command == "step":  # run's options but --quiet
        written -= {"-q", "--quiet"}
    options = _options(parser)
    assert [spellings for spellings in options if not written & set(spellings)] == []
    assert written <= {spelling for spellings in options for spelling in spellings}
    if command == "step":
        assert "[run's options but --quiet]" in _row("step")
        assert _options(parser) == [o for o in _options(_commands()["run"])
                                    if o != ("-q", "--quiet")]
