"""The ``dualtip`` command line. Bad input exits 2 with a one-line message, never a traceback."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from dualtip.supervisor.inputs.yaml_lines import InputError
from dualtip.supervisor.registry import PluginError

__all__ = ["COMMANDS", "CommandTable", "main"]

EXIT_OK, EXIT_FAILED, EXIT_INPUT = 0, 1, 2
MAX_TIME = 900.0
"""s: the default simulated-time limit of a run."""
HUMAN_MAX_TIME = 3600.0
"""s: the default limit with a person operating (a whole sphere by hand: < 5 min)."""
LOCALHOST = "127.0.0.1"

Configure = Callable[[argparse.ArgumentParser], None]


class CommandTable:
    """Sub-commands by name: each with its help, ``configure(parser)`` adding its options,
    and the function that runs it (``dualtip COMMAND`` here, ``dualtip bench NAME`` too)."""

    def __init__(self):
        self.entries: dict[str, tuple[str, Configure, Callable[[argparse.Namespace], int]]] = {}

    def register(self, name: str, help: str, configure: Configure):
        """Decorator registering the function that runs sub-command ``name``."""

        def register(function):
            self.entries[name] = (help, configure, function)
            return function

        return register

    def add_to(self, parser: argparse.ArgumentParser, dest: str, metavar: str) -> None:
        """One sub-parser per registered name, its options added by its ``configure``."""
        sub = parser.add_subparsers(dest=dest, required=True, metavar=metavar)
        for name, (help, configure, _) in self.entries.items():
            configure(sub.add_parser(name, help=help, description=help))

    def run(self, name: str, args: argparse.Namespace) -> int:
        return self.entries[name][2](args)


COMMANDS = CommandTable()
command = COMMANDS.register


def positive(kind: type = float):
    """An argparse type: a number of ``kind`` greater than zero (else a usage error, exit 2)."""

    def convert(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a {kind.__name__}, got {text!r}") from None
        if not value > 0:
            raise argparse.ArgumentTypeError(f"must be greater than 0, got {text!r}")
        return value

    return convert


def length(text: str) -> float:
    """An argparse type: a length with its unit (``0.3 um``), in m (else exit 2)."""
    from dualtip.supervisor.inputs.units import parse_quantity

    try:
        value = parse_quantity(text, "m", unit_required=True)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{exc} (e.g. '0.3 um')") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be a positive length, got {text!r}")
    return value


def _run_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("protocol", type=Path, help="assembly protocol (YAML)")
    parser.add_argument("--config", type=Path, help="rig configuration replacing the protocol's")
    parser.add_argument("--sim", type=Path,
                        help="simulation configuration replacing the protocol's")
    parser.add_argument("--seed", type=int, help="seed of the simulated rig's noise")
    parser.add_argument("--rig", default="sim", help="rig adapter NAME[:ARG] (default: sim)")
    plugin_options(parser)
    parser.add_argument("--feedback", choices=("feel", "assist"),
                        help="pick-and-place feedback scheme, overriding the protocol")
    parser.add_argument("--max-time", type=positive(float), default=None,
                        help=f"simulated-time limit, s (default {MAX_TIME:g}; "
                             f"{HUMAN_MAX_TIME:g} with --operator human)")
    parser.add_argument("--json", action="store_true",
                        help="print the summary as one JSON object on the last line")
    parser.add_argument("--record", type=Path, metavar="PATH.h5",
                        help="record every tick and event to an HDF5 file")
    parser.add_argument("--force", action="store_true",
                        help="overwrite an existing recording")
    parser.add_argument("--sim-fault", action="append", default=[], type=sim_fault,
                        metavar="KIND@TIME",
                        help="inject a fault in the simulated rig at TIME, e.g. "
                             "photodiode_dropout@1.5s (repeatable; docs/faults.md)")
    parser.add_argument("--realtime", action="store_true",
                        help="pin the loop to a core and ask for SCHED_FIFO (for hardware; "
                             "says on stderr what it got)")
    view_options(parser)


def view_options(parser: argparse.ArgumentParser) -> None:
    """``--view`` and its options (docs/view.md)."""
    parser.add_argument("--view", action="store_true",
                        help="serve a live 3-D view of the run on 127.0.0.1 (needs the "
                             "extra 'view'; docs/view.md)")
    parser.add_argument("--port", type=positive(int), default=8080,
                        help="the view's port (default 8080)")
    parser.add_argument("--speed", type=non_negative, default=1.0,
                        help="with --view, simulated seconds per wall second (default 1; "
                             "0: as fast as it can)")
    parser.add_argument("--show-truth", action="store_true", dest="show_truth",
                        help="with --view on the simulated rig, draw the true spheres too")
    parser.add_argument("--host", default=None,
                        help="with --view, the address to serve the page on (default "
                             "127.0.0.1, this machine only; another one is warned about)")
    parser.add_argument("--operator", choices=("sim", "human"), default="sim",
                        help="who operates: the simulated operator (default) or a person at "
                             "the page (needs --view; the simulated rig)")


def non_negative(text: str) -> float:
    """An argparse type: a finite number ≥ 0 (else a usage error, exit 2)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not 0.0 <= value < float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number ≥ 0, got {text!r}")
    return value


def plugin_options(parser: argparse.ArgumentParser) -> None:
    """``--plugin MODULE`` and ``--disable-plugin NAME``: every command that loads plugins."""
    parser.add_argument("--plugin", action="append", default=[], metavar="MODULE",
                        help="load one more plugin module (repeatable)")
    parser.add_argument("--disable-plugin", action="append", default=[], metavar="NAME",
                        dest="disable_plugin",
                        help="block a plugin by name, built-in or not (repeatable; "
                             "`dualtip plugins` lists the names)")


def sim_fault(text: str) -> tuple[str, float]:
    """``KIND@TIME`` → ``(kind, seconds)``; TIME may carry a unit (``1.5s``, ``200 ms``)."""
    from dualtip.supervisor.inputs.units import parse_quantity

    kind, at, when = text.partition("@")
    if not at or not kind.strip() or not when.strip():
        raise argparse.ArgumentTypeError(f"expected KIND@TIME (e.g. photodiode_dropout@1.5s), "
                                         f"got {text!r}")
    try:
        seconds = parse_quantity(when.strip(), "s")
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{text!r}: {exc}") from None
    if not 0.0 <= seconds < float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r}: TIME must be a finite time ≥ 0 s")
    return kind.strip(), seconds


def run_options(args: argparse.Namespace):
    """``RunOptions`` from the options ``_run_options`` defines (``run`` and ``step``)."""
    from dualtip.supervisor.run import RunOptions

    if args.sim_fault and args.rig.partition(":")[0] != "sim":
        raise InputError("--sim-fault", None, "", f"needs the sim rig, not {args.rig!r}")
    extra = {"sim_faults": tuple(args.sim_fault)}
    human = getattr(args, "operator", "sim") == "human"
    if human:
        extra["desk"] = human_desk(args)
    max_time = args.max_time or (HUMAN_MAX_TIME if human else MAX_TIME)
    return RunOptions(protocol=args.protocol, config=args.config, sim=args.sim,
                      seed=args.seed, rig=args.rig, plugins=tuple(args.plugin),
                      disabled=tuple(args.disable_plugin),
                      feedback=args.feedback, max_time=max_time, extra=extra)


def human_desk(args: argparse.Namespace):
    """``--operator human``: the page's desk (``dualtip.supervisor.view.operator.Desk``)
    with a fresh control token; bad input (exit 2) without ``--view``, off the simulated
    rig, or paced other than the wall clock."""
    if not args.view:
        raise InputError("--operator human", None, "",
                         "needs --view: the page is the person's console and handle")
    if args.rig.partition(":")[0] != "sim":
        raise InputError("--operator human", None, "", f"needs the sim rig, not {args.rig!r} "
                         "(on hardware the person holds the haptic device)")
    if args.speed != 1.0:
        raise InputError("--speed", None, "", "a person operates on the wall clock: "
                         "--operator human runs at speed 1")
    from dualtip.supervisor.view.access import Access
    from dualtip.supervisor.view.operator import Desk

    return Desk(Access(), stepping=args.command == "step")


def run_protocol(args: argparse.Namespace, drive: Callable[..., str | None]) -> int:
    """Prepare a run, record it if asked, let ``drive(run)`` tick it, print the summary.

    ``drive`` returns a reason to put in the summary (e.g. the operator quit) or None;
    ``--realtime`` holds while it drives (``realtime_grant``). The
    recording is closed with the summary whatever happens, so nothing ticked is lost. A run
    ended by SIGTERM or SIGHUP exits 143 or 129 once the hold and the summary are done.
    """
    from dualtip.supervisor.run import prepare, summarise
    from dualtip.supervisor.tick.ending import EXIT_STATUS

    view = getattr(args, "view", False)
    if view:
        from dualtip.supervisor.view.session import require_viser

        require_viser()
    options = run_options(args)
    args.desk = options.extra.get("desk")  # the person's desk: the view's, and step's reader
    run = prepare(options)
    session = _view_session(run, args) if view else None
    try:
        recorder = _recorder(run, args)
    except BaseException:
        if session is not None:
            session.close()
        raise
    observe = run.registry.observe
    observe("dualtip_run_started", protocol=run.loaded.protocol, config=run.loaded.rig)
    reason = None
    mode = realtime_grant() if args.realtime else None
    try:
        reason = drive(run)
    except BaseException:
        if session is not None:
            session.close()
        raise
    finally:
        if mode is not None:
            mode.__exit__(None, None, None)
            _print_pacing(run.setup.clock)
        if run.setup.close is not None:
            run.setup.close()
        summary = summarise(run)
        if reason is not None:
            summary["reason"] = reason
        if recorder is not None:
            recorder.close(summary)
            if recorder.failure is not None:
                summary["recording"] = recorder.failure
        observe("dualtip_run_finished", summary=summary)
    _print_summary(summary, as_json=args.json)
    if session is not None:
        try:
            session.linger()
        finally:
            session.close()
    if run.loop.ending in EXIT_STATUS:
        return EXIT_STATUS[run.loop.ending]
    return EXIT_OK if summary["ok"] else EXIT_FAILED


def quiet_option(parser: argparse.ArgumentParser) -> None:
    """``--quiet``: no progress on standard error (it is shown only on a terminal anyway)."""
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="no progress line on standard error (none is drawn when "
                             "standard error is not a terminal)")


def _run_command_options(parser: argparse.ArgumentParser) -> None:
    _run_options(parser)
    quiet_option(parser)


def realtime_grant():
    """``--realtime``: enter ``dualtip.supervisor.tick.realtime.Realtime`` and say on stderr
    what was granted and what was refused; the context manager to leave."""
    from dualtip.supervisor.tick.realtime import Realtime

    mode = Realtime()
    grant = mode.__enter__()
    for warning in grant.warnings:
        print(f"dualtip: warning: {warning}", file=sys.stderr)
    print(f"dualtip: {grant.describe()}", file=sys.stderr)
    return mode


def _print_pacing(clock) -> None:
    """After a ``--realtime`` run, say on stderr how its wall clock paced the loop."""
    from dualtip.supervisor.tick.pacing import describe_report

    report = getattr(clock, "report", None)
    if report is None:
        return
    done = report()
    if done is None:
        return
    print(f"dualtip: clock: {describe_report(done)}", file=sys.stderr)


@command("run", "run a protocol (on the simulated rig by default)", _run_command_options)
def run_command(args: argparse.Namespace) -> int:
    from dualtip.supervisor.cli.progress import progress_for

    progress = progress_for(args)

    def drive(run) -> None:
        with progress, progress.watch(run):
            run.loop.run()

    return run_protocol(args, drive)


def _view_session(run, args: argparse.Namespace):
    """The run's live view (``--view``), serving already; with ``--operator human`` the
    page is the console (``args.desk``)."""
    from dualtip.supervisor.view.session import ViewOptions, ViewSession

    session = ViewSession(run, ViewOptions(
        port=args.port, speed=args.speed, truth=args.show_truth,
        host=args.host or LOCALHOST, desk=args.desk))
    try:
        session.open()
    except OSError as exc:
        session.close()
        raise InputError("--port", None, "", f"cannot serve the view ({exc})") from None
    return session


def _recorder(run, args: argparse.Namespace):
    """The run's recorder when ``--record`` was given; an existing file is bad input."""
    if args.record is None:
        return None
    from dualtip.supervisor.records.hdf5 import RecordingExists, RecordingRefused
    from dualtip.supervisor.records.run_recorder import RunRecorder

    overwritten = _input_at(run, args.record)
    if overwritten is not None:
        raise InputError(args.record, None, "--record",
                         f"is {overwritten} of this run: refusing to overwrite it")
    try:
        return RunRecorder(run, args.record, force=args.force)
    except RecordingExists:
        raise InputError(args.record, None, "--record",
                         "the recording already exists; pass --force to overwrite it") from None
    except RecordingRefused as exc:
        raise InputError(args.record, None, "--record", str(exc)) from None
    except OSError as exc:
        raise InputError(args.record, None, "", f"cannot write recording ({exc})") from None


def _input_at(run, path: Path) -> str | None:
    """Which input of ``run`` (protocol, rig or sim configuration, a plugin file) ``path``
    is, or None; compared after resolving links, so no name of it slips through."""
    loaded, manager = run.loaded, run.registry.manager
    inputs = {"the protocol": loaded.path, "the rig configuration": loaded.rig_path,
              "the simulation configuration": loaded.sim_path}
    for name in run.registry.imported:
        source = getattr(manager.get_plugin(name), "__file__", None)
        if source:
            inputs[f"the plugin module {name}"] = Path(source)
    target = path.resolve()
    return next((name for name, source in inputs.items() if Path(source).resolve() == target),
                None)


def _plot_options(parser: argparse.ArgumentParser) -> None:
    from dualtip.supervisor.records.figures import FIGURES

    parser.add_argument("recording", type=Path, help="a recording made with --record")
    parser.add_argument("--figure", required=True, choices=sorted(FIGURES),
                        help="which figure to draw")
    parser.add_argument("-o", "--output", type=Path, help="PNG to write (default: next to "
                        "the recording, named after the figure)")
    parser.add_argument("--task", metavar="TASKS", help="the tasks to draw: a number (2), a "
                        "state prefix (task2) or a sphere id (s2), several joined by commas, "
                        "or 'all' (default: the first task with the figure's phase; the "
                        "pyramid draws every task)")
    parser.add_argument("--data", action="store_true", help="also write the figure's data "
                        "as CSV beside the PNG (same name, .csv; SI units)")


@command("plot", "draw a standard figure from a recording", _plot_options)
def plot_command(args: argparse.Namespace) -> int:
    from dualtip.supervisor.records.figures import render

    if not args.recording.is_file():
        raise InputError(args.recording, None, "", "no such recording")
    out = args.output or args.recording.with_name(f"{args.recording.stem}-{args.figure}.png")
    try:
        paths = render(args.recording, args.figure, out, tasks=args.task, data=args.data)
    except (ValueError, OSError) as exc:
        raise InputError(args.recording, None, args.figure, str(exc)) from None
    for path in paths:
        print(path)
    return EXIT_OK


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


def _version() -> str:
    """The installed distribution's version (``unknown`` when run from an uninstalled tree)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("dualtip")
    except PackageNotFoundError:
        return "unknown"


def build_parser() -> argparse.ArgumentParser:
    # register the sub-commands: bench; validate, step, plugins, graph; check
    from dualtip.supervisor import bench  # noqa: F401
    from dualtip.supervisor.cli import check, commands, view  # noqa: F401

    parser = argparse.ArgumentParser(
        prog="dualtip", description="Supervisor for haptic teleoperated 3D microassembly with a "
        "dual-tip AFM gripper, on a simulated rig or real hardware.")
    parser.add_argument("--version", action="version", version=f"dualtip {_version()}")
    COMMANDS.add_to(parser, "command", "COMMAND")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``dualtip`` console script; returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: usage error (2) or --help (0), already printed
        return int(exc.code or 0)
    try:
        return COMMANDS.run(args.command, args)
    except (InputError, PluginError) as exc:
        for line in str(exc).split("\n"):
            print(f"dualtip: error: {line}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("dualtip: interrupted", file=sys.stderr)
        return EXIT_FAILED


if __name__ == "__main__":
    from dualtip.supervisor.cli.main import main as package_main  # where commands register

    sys.exit(package_main())
