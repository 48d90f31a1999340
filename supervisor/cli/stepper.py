"""Step-through: run a protocol, stopping at every phase boundary for an operator command.

The run is the one ``dualtip run`` prepares; stepping only gates phase boundaries. The
setup's clock is wrapped by a ``SteppingClock``: after the tick in which the machine entered
a new leaf (or an automatic transition began to wait for ``confirm``), its ``wait_until``
shows the status block and reads commands before time advances, so the world and the
simulated operator (who keeps the hand on the handle while the loop ticks) are frozen while
the operator thinks. The commands (`COMMANDS`) may be shortened to any unambiguous prefix and
have aliases (``n`` is ``next``); the event commands are fired only where the machine has
them, and ``help`` says where that is for this protocol.

Ctrl-C while the run ticks holds the rig through the supervisor's own ``pause`` (actuators
held, haptic force ramped to zero) and asks whether to continue (``resume``) or abort; at the
prompt the rig is stopped already and Ctrl-C only asks again. End of input counts as
``quit``: a script that runs out of commands never drives the rig on unattended. Every
ending (``abort``, ``quit``, end of input) goes through the loop's common hold: the haptic
force ramps to zero over ``safety.fault_ramp`` (``dualtip.supervisor.tick.ending``). On a
terminal commands are read with line editing, history (Up recalls the last command) and Tab
completion; from a pipe, each command read is echoed after the prompt so the output is a
readable transcript. Stepping needs a virtual clock: on a real-time clock a pause would be
counted as overruns.
"""

from __future__ import annotations

import shutil
import signal
import sys
from collections.abc import Callable
from contextlib import contextmanager
from typing import TextIO

from dualtip.supervisor.cli.screen import Screen, status_rows
from dualtip.supervisor.machine.hierarchy import TERMINAL
from dualtip.supervisor.registry import PluginError
from dualtip.supervisor.run import Run
from dualtip.supervisor.tick.ending import QUIT, RunEnded

__all__ = ["ALIASES", "COMMANDS", "INTERRUPT", "Quit", "Stepper", "SteppingClock", "resolve"]

COMMANDS = {
    "next": "run to the next phase boundary (also: an empty line)",
    "continue": "run to the end without stopping; when paused, resume and go on as before",
    "status": "show the status block again",
    "confirm": "take the transition the phase waits for (the prompts that end '…then confirm')",
    "pause": "hold the rig: actuators held, haptic force ramped to zero",
    "resume": "leave the pause: the paused phase is entered afresh",
    "reset": "leave a fault: the interrupted phase is entered afresh",
    "again": "re-align and pick the same sphere again",
    "abort": "abort the task; the run ends failed",
    "quit": "stop now and print the summary (also: end of input)",
    "help": "list the commands, and where each event command applies",
}
EVENTS = ("confirm", "pause", "resume", "reset", "again", "abort")
"""Commands that fire the machine event of the same name."""
ALIASES = {"n": "next", "c": "continue", "s": "status", "q": "quit", "exit": "quit",
           "h": "help", "?": "help"}
PROMPT = "step> "
INTERRUPT = "\x03"
"""What a reader returns when Ctrl-C was pressed at the prompt."""


class Quit(RunEnded):
    """The operator asked to stop the run where it is (the loop winds down)."""

    def __init__(self):
        super().__init__(QUIT)


def resolve(word: str) -> tuple[str | None, str]:
    """The command ``word`` names (an alias, a command or an unambiguous prefix of one), or
    ``(None, why not)``."""
    word = word.strip().lower()
    if not word:
        return "next", ""
    if word in ALIASES:
        return ALIASES[word], ""
    if word in COMMANDS:
        return word, ""
    matches = [name for name in COMMANDS if name.startswith(word)]
    if len(matches) == 1:
        return matches[0], ""
    if matches:
        return None, f"{word!r} is ambiguous: {', '.join(matches)}"
    return None, f"unknown command {word!r}; try help"


class Stepper:
    """Shows each phase boundary of ``run`` and obeys the operator's commands.

    ``read`` returns the next command line, `INTERRUPT` for Ctrl-C, or None at end of input.
    """

    def __init__(self, run: Run, read: Callable[[], str | None], out: TextIO,
                 screen: Screen | None = None):
        # the supervisor, the loop's command and clamp reports, not the run: this stepper
        # becomes part of the setup's clock, and the run holds its evaluator (the truth)
        self.supervisor = run.supervisor
        self.command, self.clamps = run.loop.command, run.loop.safety.reports
        self.tasks = [f"{c.task.kind} {c.task.sphere}" for c in run.supervisor.run.tasks]
        self.read, self.out = read, out
        self.screen = screen or Screen()
        self.boundary = True
        self.entered_at = 0.0
        self.running_on = False
        self.interrupted = False
        self.asking = False
        self.pending: str | None = None
        supervisor = run.supervisor
        notify = supervisor.notify

        def entered(t: float, event: str, source: str, dest: str) -> None:
            if notify is not None:
                notify(t, event, source, dest)
            self.boundary, self.entered_at = True, t

        supervisor.notify = entered

    # -- between ticks ----------------------------------------------------------------------

    def between_ticks(self) -> None:
        """Called before time advances: hold on Ctrl-C, stop where a phase began or where an
        automatic transition waits for ``confirm``, and take commands there."""
        sup = self.supervisor
        if self.interrupted:
            self.interrupted, self.asking = False, True
            if not self._fire("pause"):
                self.boundary = True
        if sup.pending != self.pending:
            self.pending = sup.pending
            self.boundary = self.boundary or self.pending is not None
        self.at_boundary()

    def at_boundary(self) -> None:
        """If a new phase was entered, show it and take commands."""
        while self.boundary:
            self.boundary = False
            if self.running_on and not self.asking:
                self._print(self._header())
                continue
            self.show()
            if self.supervisor.state in TERMINAL:
                return
            if self.asking:
                self._print("   Ctrl-C: the rig is held. continue (resume the run) or abort? "
                            "(quit stops here, help lists the commands)")
                self.asking = False
            while not self._obey(self._command()):
                pass

    def _header(self) -> str:
        sup = self.supervisor
        head = sup.state.partition(".")[0]
        where = ""
        if head.startswith("task") and head[4:].isdigit():
            index = int(head[4:])
            if 0 < index <= len(self.tasks):
                where = f"   task {index}/{len(self.tasks)}: {self.tasks[index - 1]}"
        return f"== {sup.state}  (t = {self.entered_at:.3f} s){where}"

    def show(self) -> None:
        """The status block: state, prompt, Table III step, switches, handle and haptic
        force, driven point and its frame, signals, guide fit, clamps and faults."""
        sup = self.supervisor
        frame = getattr(sup.phase, "actuator", None)
        rows = status_rows(sup, self.command, self.clamps, frame)
        if sup.pending is not None:
            rows.insert(0, ("waiting", f"'{sup.pending}' detected: type confirm to take it",
                            "warn"))
        for line in self.screen.block(self._header(), rows):
            self._print(line)

    # -- commands ---------------------------------------------------------------------------

    def _command(self) -> str:
        line = self.read()
        return "quit" if line is None else line

    def _obey(self, line: str) -> bool:
        """Carry out command ``line``; True when the run should tick on."""
        if line == INTERRUPT:
            self._print("   Ctrl-C: the rig is already stopped at this prompt; continue, "
                        "abort or quit?")
            return False
        name, why = resolve(line)
        sup = self.supervisor
        if name is None:
            self._print(f"   {why}")
            return False
        paused = sup.state == "paused"
        if name == "next":
            return self._fire("resume") if paused else True
        if name == "continue":
            if paused:
                return self._fire("resume")
            self.running_on = True
            return True
        if name == "quit":
            raise Quit
        if name == "status":
            self.show()
        elif name == "help":
            self._help()
        elif self._fire(name):
            return True
        else:
            self._print(f"   {name}: not available in {sup.state}"
                        f"{self._where(name)}")
        return False

    def available(self, event: str) -> bool:
        """Whether ``event`` would be taken in the current state."""
        sup = self.supervisor
        if event == "confirm" and sup.pending is not None:
            return True
        return event in sup.machine.get_triggers(sup.state)

    def _fire(self, event: str) -> bool:
        """Fire ``event`` where the machine has it (nothing is recorded as rejected)."""
        return self.available(event) and self.supervisor.fire(event)

    def _where(self, event: str) -> str:
        """Where ``event`` applies in this protocol, as `` (applies in: …)``: leaves without
        the task prefix, a whole group as ``group.*``, every task leaf as one phrase."""
        machine = self.supervisor.machine
        names = machine.get_nested_state_names()
        leaves = [s for s in names if not any(o.startswith(f"{s}.") for o in names)]
        groups: dict[str, list[bool]] = {}
        for leaf in leaves:
            group = leaf.rpartition(".")[0].partition(".")[2]
            groups.setdefault(group, []).append(event in machine.get_triggers(leaf))
        places = []
        for group, has in groups.items():
            if not any(has):
                continue
            if group and all(has):
                places.append(f"{group}.*")
            else:
                places.extend(leaf.partition(".")[2] or leaf for leaf, ok in zip(
                    [s for s in leaves if s.rpartition(".")[0].partition(".")[2] == group],
                    has, strict=True) if ok)
        places = sorted(set(places))
        tasks = {f"{g}.*" for g in groups if g}
        if tasks and tasks <= set(places):
            places = ["every task phase", *(p for p in places if p not in tasks)]
        if event == "confirm":
            places.append("wherever a transition waits for it")
        return f" (applies in: {', '.join(places)})" if places else " (nowhere in this protocol)"

    def _help(self) -> None:
        aliases = {}
        for alias, name in ALIASES.items():
            aliases.setdefault(name, []).append(alias)
        for name, text in COMMANDS.items():
            also = f" [{', '.join(aliases[name])}]" if name in aliases else ""
            line = f"{text}{also}"
            if name in EVENTS:
                mark = "available here" if self.available(name) else "not here"
                line += f"; {mark}{self._where(name)}"
            for text_line in self.screen.block("", [(f"{name:<9}", line, "")])[1:]:
                self._print(text_line)
        for text_line in self.screen.block("", [("", "Commands may be shortened to an "
                                                 "unambiguous prefix; Tab completes; Ctrl-C "
                                                 "while running holds the rig and asks.", "")])[1:]:
            self._print(text_line)

    def _print(self, text: str) -> None:
        print(text, file=self.out, flush=True)


class SteppingClock:
    """Wraps a virtual clock: gives the ``Stepper`` the floor before time advances.

    It becomes the setup's clock, so what it wraps stays private: the stepper holds the
    whole run, its evaluator (the simulator's truth) included, which nothing the loop holds
    may hand out.
    """

    def __init__(self, clock, stepper: Stepper):
        if clock.realtime:
            raise PluginError("dualtip step needs a rig adapter with a virtual clock")
        self._clock, self._stepper = clock, stepper
        self.realtime = False

    def now(self) -> float:
        return self._clock.now()

    def wait_until(self, t: float) -> None:
        self._stepper.between_ticks()
        self._clock.wait_until(t)


def _complete_with_readline() -> None:
    """Line editing and history for ``input()``, and Tab completing the command names."""
    try:
        import readline
    except ImportError:  # a Python built without it: plain input
        return
    words = sorted({*COMMANDS, *ALIASES})

    def complete(text: str, state: int) -> str | None:
        matches = [w for w in words if w.startswith(text.lower())]
        return matches[state] + " " if state < len(matches) else None

    readline.set_completer(complete)
    readline.set_completer_delims(" \t")
    if "libedit" in (readline.__doc__ or ""):
        readline.parse_and_bind("bind ^I rl_complete")
    else:
        readline.parse_and_bind("tab: complete")


def line_reader(stream: TextIO, out: TextIO) -> Callable[[], str | None]:
    """Commands from ``stream``: ``input()`` with a prompt, line editing, history and Tab
    completion on a terminal, else plain lines echoed after the prompt (so a piped session
    prints a transcript). Ctrl-C at the prompt gives `INTERRUPT`."""
    if stream is sys.stdin and stream.isatty():
        _complete_with_readline()

        def read_tty() -> str | None:
            try:
                return input(PROMPT)
            except EOFError:
                return None
            except KeyboardInterrupt:
                print(file=out, flush=True)
                return INTERRUPT

        return read_tty

    def read_pipe() -> str | None:
        line = stream.readline()
        if not line:
            print(f"{PROMPT}(end of input: quit)", file=out, flush=True)
            return None
        print(f"{PROMPT}{line.rstrip()}", file=out, flush=True)
        return line

    return read_pipe


@contextmanager
def _ctrl_c_holds(stepper: Stepper):
    """While ticking, Ctrl-C sets ``stepper.interrupted`` (acted on between ticks, so a tick
    is never cut in half); at the prompt it raises as usual (the reader turns it into
    `INTERRUPT`)."""
    if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield  # not the main thread's default handling (e.g. a test harness): leave it
        return

    def held(signum, frame) -> None:
        stepper.interrupted = True

    read = stepper.read

    def read_with_default() -> str | None:
        signal.signal(signal.SIGINT, signal.default_int_handler)
        try:
            return read()
        finally:
            signal.signal(signal.SIGINT, held)

    stepper.read = read_with_default
    signal.signal(signal.SIGINT, held)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
        stepper.read = read


def step_through(run: Run, read: Callable[[], str | None], out: TextIO) -> bool:
    """Tick ``run`` to its end (or a ``quit``), stopping at each phase boundary; True when
    the operator quit."""
    tty = getattr(out, "isatty", lambda: False)()
    screen = Screen(width=shutil.get_terminal_size().columns if tty else 100, colour=tty)
    stepper = Stepper(run, read, out, screen)
    run.setup.clock = SteppingClock(run.setup.clock, stepper)
    print("step: type help for the commands (Tab completes; Ctrl-C holds the rig)",
          file=out, flush=True)
    with _ctrl_c_holds(stepper):
        run.loop.run()
    if run.loop.ending == QUIT:
        print(f"   quit in {run.supervisor.state}", file=out, flush=True)
        return True
    return False
