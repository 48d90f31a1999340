"""Every option of every command and benchmark says what it does in ``--help``."""

import argparse

from dualtip.supervisor.cli.main import build_parser


def parsers(parser: argparse.ArgumentParser, name: str = "dualtip"):
    """``(command line, parser)`` of ``parser`` and of every sub-command below it."""
    yield name, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub, child in action.choices.items():
                yield from parsers(child, f"{name} {sub}")


def test_every_option_has_help_text():
    undocumented = [f"{name} {action.option_strings[0] if action.option_strings else action.dest}"
                    for name, parser in parsers(build_parser())
                    for action in parser._actions
                    if not isinstance(action, argparse._HelpAction | argparse._SubParsersAction)
                    and not (action.help or "").strip()]
    assert undocumented == []


def test_the_walk_reaches_the_benchmarks():
    names = {name for name, _ in parsers(build_parser())}
    assert {"dualtip bench guide", "dualtip bench pyramid", "dualtip bench loop"} <= names
