"""``dualtip bench NAME``: measurements on the simulated rig (what is measured, not asserted).

Each benchmark registers itself in ``BENCHES`` (a ``CommandTable``, like the top-level
commands) and is dispatched by name: ``guide``, ``loop``, ``pyramid`` in this package.
"""

from __future__ import annotations

import argparse

from dualtip.supervisor.cli.main import CommandTable, command

__all__ = ["BENCHES", "benchmark"]

BENCHES = CommandTable()
benchmark = BENCHES.register


def _load_builtin() -> None:
    from dualtip.supervisor.bench import guide, loop, pyramid  # noqa: F401


def _configure(parser: argparse.ArgumentParser) -> None:
    _load_builtin()
    BENCHES.add_to(parser, "bench", "NAME")


@command("bench", "measure the supervisor on the simulated rig", _configure)
def bench_command(args: argparse.Namespace) -> int:
    return BENCHES.run(args.bench, args)
