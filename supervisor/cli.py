"""The ``dualtip`` command line. Bad input exits 2 with a one-line message, never a traceback."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from .registry import PluginError
from .yamlio import InputError

__all__ = ["COMMANDS", "main"]

EXIT_OK, EXIT_FAILED, EXIT_INPUT = 0, 1, 2

Configure = Callable[[argparse.ArgumentParser], None]
COMMANDS: dict[str, tuple[str, Configure, Callable[[argparse.Namespace], int]]] = {}


def command(name: str, help: str, configure: Configure):
    """Register a sub-command: ``configure(parser)`` adds its options; the function runs it."""

    def register(function):
        COMMANDS[name] = (help, configure, function)
        return function

    return register


def _run_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("protocol", type=Path, help="assembly protocol (YAML)")
    parser.add_argument("--config", type=Path, help="rig configuration replacing the protocol's")
    parser.add_argument("--sim", type=Path,
                        help="simulation configuration replacing the protocol's")
    parser.add_argument("--seed", type=int, help="seed of the simulated rig's noise")
    parser.add_argument("--rig", default="sim", help="rig adapter NAME[:ARG] (default: sim)")
    parser.add_argument("--plugin", action="append", default=[], metavar="MODULE",
                        help="load one more plugin module (repeatable)")
    parser.add_argument("--feedback", choices=("feel", "assist"),
                        help="pick-and-place feedback scheme, overriding the protocol")
    parser.add_argument("--max-time", type=float, default=900.0,
                        help="simulated-time limit, s (default 900)")
    parser.add_argument("--json", action="store_true",
                        help="print the summary as one JSON object on the last line")


@command("run", "run a protocol (on the simulated rig by default)", _run_options)
def run_command(args: argparse.Namespace) -> int:
    from .run import RunOptions, prepare, summarise

    options = RunOptions(protocol=args.protocol, config=args.config, sim=args.sim,
                         seed=args.seed, rig=args.rig, plugins=tuple(args.plugin),
                         feedback=args.feedback, max_time=args.max_time)
    run = prepare(options)
    run.loop.run()
    summary = summarise(run)
    _print_summary(summary, as_json=args.json)
    return EXIT_OK if summary["ok"] else EXIT_FAILED


def _print_summary(summary: dict, *, as_json: bool) -> None:
    if as_json:
        print(json.dumps(summary))
        return
    state = "ok" if summary["ok"] else "FAILED"
    print(f"{summary['protocol']}: {state}, final state {summary['final_state']}, "
          f"{summary['sim_time_s']:.3f} s simulated in {summary['wall_time_s']:.2f} s "
          f"({summary['ticks']} ticks)")
    for task in summary["tasks"]:
        error = task.get("error_nm")
        detail = f", error {error:.0f} nm" if isinstance(error, int | float) else ""
        print(f"  {task['kind']} {task['sphere']}: {task['outcome']}{detail}")
    if "fault" in summary:
        print(f"  fault: {summary['fault']}")


def build_parser() -> argparse.ArgumentParser:
    from . import bench  # noqa: F401 - registers the ``bench`` command

    parser = argparse.ArgumentParser(prog="dualtip", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (help, configure, _) in COMMANDS.items():
        configure(sub.add_parser(name, help=help, description=help))
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``dualtip`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    _, _, function = COMMANDS[args.command]
    try:
        return function(args)
    except (InputError, PluginError) as exc:
        print(f"dualtip: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("dualtip: interrupted", file=sys.stderr)
        return EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
