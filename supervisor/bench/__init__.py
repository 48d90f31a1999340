"""``dualtip bench NAME``: measurements on the simulated rig (what is measured, not asserted).

Each benchmark registers itself in ``BENCHES`` (name → help, configure, run) and is
dispatched by name; the guide benchmark is ``supervisor.bench.guide``.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

from ..cli import command

__all__ = ["BENCHES", "benchmark"]

Configure = Callable[[argparse.ArgumentParser], None]
BENCHES: dict[str, tuple[str, Configure, Callable[[argparse.Namespace], int]]] = {}


def benchmark(name: str, help: str, configure: Configure):
    """Register a benchmark: ``configure(parser)`` adds its options; the function runs it."""

    def register(function):
        BENCHES[name] = (help, configure, function)
        return function

    return register


def _load_builtin() -> None:
    from . import guide, loop, pyramid  # noqa: F401


def _configure(parser: argparse.ArgumentParser) -> None:
    _load_builtin()
    sub = parser.add_subparsers(dest="bench", required=True, metavar="NAME")
    for name, (help, configure, _) in BENCHES.items():
        configure(sub.add_parser(name, help=help, description=help))


@command("bench", "measure the supervisor on the simulated rig", _configure)
def bench_command(args: argparse.Namespace) -> int:
    _, _, function = BENCHES[args.bench]
    return function(args)
