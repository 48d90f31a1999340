"""How a run ends when it does not finish on its own: one hold for every path (issue 16).

A run finishes in ``done``, ``failed`` or a settled ``fault``; it may also be stopped — the
time limit, the operator quitting (``dualtip step``'s ``quit`` or end of input), a signal
(SIGINT, SIGTERM, SIGHUP), an exception anywhere. Every one of these, and the finishing
states too, ends through ``Loop.wind_down``: the haptic force ramps linearly from the last
force applied to zero over ``safety.fault_ramp`` while no actuator receives a set-point,
then the rig is stopped. The summary's ``reason`` says which ending it was
(``Loop.ending``).

A signal only sets the loop's ending while a tick runs (the tick completes, the loop then
winds down); between ticks — while the clock waits, or while ``dualtip step`` waits for a
command — it raises ``RunEnded`` at once, ending that wait. Once the ramp has begun, further
signals change nothing: a second Ctrl-C does not cut the ramp short.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["EXIT_STATUS", "QUIT", "SIGNAL_REASONS", "TIME_LIMIT", "RunEnded",
           "ending_on_signals"]

TIME_LIMIT = "time limit reached"
QUIT = "quit by the operator"
SIGNAL_REASONS = {
    name: reason for name, reason in (("SIGINT", "interrupted"), ("SIGTERM", "terminated"),
                                      ("SIGHUP", "hung up"))
    if hasattr(signal, name)
}
"""The summary's ``reason`` for each signal that ends a run."""
EXIT_STATUS = {
    reason: 128 + getattr(signal, name) for name, reason in SIGNAL_REASONS.items()
    if name != "SIGINT"
}
"""``dualtip run``'s exit status after SIGTERM (143) or SIGHUP (129), as a shell reports a
process killed by them, once the hold and the summary are done; Ctrl-C exits 1 as ever."""


class RunEnded(BaseException):
    """Ends the run where it is (between ticks), for ``reason``. A ``BaseException``, so a
    plugin's ``except Exception`` cannot swallow it."""

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason


@contextmanager
def ending_on_signals(loop) -> Iterator[None]:
    """While the block runs, SIGINT, SIGTERM and SIGHUP call ``loop.request_end(reason)``
    instead of killing the process; the previous handlers are restored after. A SIGINT
    handler of the caller's own (not Python's default) is kept. Off the main thread (where
    Python allows no handler) nothing is installed."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    reasons = {getattr(signal, name): reason for name, reason in SIGNAL_REASONS.items()}

    def handler(signum: int, frame) -> None:
        loop.request_end(reasons[signum])

    if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        reasons.pop(signal.SIGINT)  # its caller handles Ctrl-C (``dualtip step`` holds, asks)
    previous = {number: signal.signal(number, handler) for number in reasons}
    try:
        yield
    finally:
        for number, old in previous.items():
            signal.signal(number, old)
