"""Step-through: run a protocol, stopping at every phase boundary for an operator command.

The run is the one ``dualtip run`` prepares; stepping only gates phase boundaries. The
setup's clock is wrapped by a ``SteppingClock``: after the tick in which the machine entered
a new leaf, its ``wait_until`` shows the phase and reads commands before time advances, so
the world and the simulated operator (who keeps the hand on the handle while the loop ticks)
are frozen while the operator thinks. Commands:

    next (or an empty line)   run to the next phase boundary
    continue                  run to the end, printing one line per phase
    status                    show the current phase again
    again                     re-align and pick the same sphere again (fires ``again``)
    abort                     abort the task (fires ``abort``: the run ends ``failed``)
    quit                      stop now and print the summary
    help                      list the commands

End of input counts as ``quit``: a script that runs out of commands never drives the rig on
unattended. Every ending (``abort``, ``quit``, end of input, Ctrl-C) goes through the loop's
common hold: the haptic force ramps to zero over ``safety.fault_ramp``
(``dualtip.supervisor.tick.ending``). On a terminal the prompt is ``step> ``; from a pipe,
each command read is echoed after the prompt so the output is a readable transcript.
Stepping needs a virtual clock: on a real-time clock a pause would be counted as overruns.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import TextIO

from dualtip.supervisor.machine.hierarchy import TERMINAL
from dualtip.supervisor.registry import PluginError
from dualtip.supervisor.run import Run
from dualtip.supervisor.tick.ending import QUIT, RunEnded

__all__ = ["COMMANDS", "Quit", "Stepper", "SteppingClock"]

COMMANDS = {
    "next": "run to the next phase boundary (also: an empty line)",
    "continue": "run to the end without stopping",
    "status": "show the current phase again",
    "again": "re-align and pick the same sphere again",
    "abort": "abort the task; the run ends failed",
    "quit": "stop now and print the summary (also: end of input)",
    "help": "list the commands",
}
PROMPT = "step> "
NM, NN, UM = 1e9, 1e9, 1e6


class Quit(RunEnded):
    """The operator asked to stop the run where it is (the loop winds down)."""

    def __init__(self):
        super().__init__(QUIT)


class Stepper:
    """Shows each phase boundary of ``run`` and obeys the operator's commands.

    ``read`` returns the next command line, or None at end of input.
    """

    def __init__(self, run: Run, read: Callable[[], str | None], out: TextIO):
        # the supervisor and the console, not the run: this stepper becomes part of the
        # setup's clock, and the run holds its evaluator (the simulator's truth)
        self.supervisor, self.console = run.supervisor, run.setup.console
        self.read, self.out = read, out
        self.boundary = True
        self.entered_at = 0.0
        self.running_on = False
        supervisor = run.supervisor
        notify = supervisor.notify

        def entered(t: float, event: str, source: str, dest: str) -> None:
            if notify is not None:
                notify(t, event, source, dest)
            self.boundary, self.entered_at = True, t

        supervisor.notify = entered

    # -- the boundary -----------------------------------------------------------------------

    def at_boundary(self) -> None:
        """Called between ticks: if a new phase was entered, show it and take commands."""
        while self.boundary:
            self.boundary = False
            if self.running_on:
                self._print(f"== {self.supervisor.state}  (t = {self.entered_at:.3f} s)")
                continue
            self.show()
            if self.supervisor.state in TERMINAL:
                return
            while not self._obey(self._command()):
                pass

    def show(self) -> None:
        """The phase block: state, switches, couplings, detectors and automation, key
        readings, the prompt."""
        sup = self.supervisor
        phase, sig = sup.phase, sup.signals
        self._print(f"== {sup.state}  (t = {self.entered_at:.3f} s)")
        if phase is not None and sup.state not in TERMINAL:
            spec = phase.spec
            couplings = "  ".join(f"{'xyz'[axis]}: {c!r}" for axis, c in phase.couplings)
            self._print(f"   actuator: {spec.actuator or 'none'}   "
                        f"photodiode: {spec.photodiode or 'none'}   "
                        f"couplings: {couplings or 'none'}")
            self._print(f"   detectors: {', '.join(spec.detectors) or 'none'}   "
                        f"automation: {spec.automation or 'none'}")
        self._print(f"   readings: A_I {sig.amplitude_I * NM:.1f} nm  "
                    f"A_II {sig.amplitude_II * NM:.1f} nm  F_I {sig.force_I * NN:.1f} nN  "
                    f"F_II {sig.force_II * NN:.1f} nN  tip (x,y,z) ({sig.tip_x * UM:.3f}, "
                    f"{sig.tip_y * UM:.3f}, {sig.tip_z * UM:.3f}) µm")
        prompt = sup.prompt
        if prompt:
            self._print(f"   prompt: {prompt}")

    # -- commands ---------------------------------------------------------------------------

    def _command(self) -> str:
        line = self.read()
        return "quit" if line is None else (line.strip().lower() or "next")

    def _obey(self, command: str) -> bool:
        """Carry out ``command``; True when the run should tick on."""
        sup = self.supervisor
        if command == "next":
            return True
        if command == "continue":
            self.running_on = True
            return True
        if command == "quit":
            raise Quit
        if command == "status":
            self.show()
        elif command == "help":
            for name, text in COMMANDS.items():
                self._print(f"   {name:<9} {text}")
        elif command in ("again", "abort"):
            if sup.fire(command):
                return True
            self._print(f"   {command}: not available in {sup.state}")
        else:
            self._print(f"   unknown command {command!r}; try help")
        return False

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
        self._stepper.at_boundary()
        self._clock.wait_until(t)


def line_reader(stream: TextIO, out: TextIO) -> Callable[[], str | None]:
    """Commands from ``stream``: ``input()`` with a prompt on a terminal, else plain lines
    echoed after the prompt (so a piped session prints a transcript)."""
    if stream is sys.stdin and stream.isatty():
        def read_tty() -> str | None:
            try:
                return input(PROMPT)
            except EOFError:
                return None

        return read_tty

    def read_pipe() -> str | None:
        line = stream.readline()
        if not line:
            print(f"{PROMPT}(end of input: quit)", file=out, flush=True)
            return None
        print(f"{PROMPT}{line.rstrip()}", file=out, flush=True)
        return line

    return read_pipe


def step_through(run: Run, read: Callable[[], str | None], out: TextIO) -> bool:
    """Tick ``run`` to its end (or a ``quit``), stopping at each phase boundary; True when
    the operator quit."""
    stepper = Stepper(run, read, out)
    run.setup.clock = SteppingClock(run.setup.clock, stepper)
    run.loop.run()
    if run.loop.ending == QUIT:
        print(f"   quit in {run.supervisor.state}", file=out, flush=True)
        return True
    return False
