"""Closing a rig's devices on every exit path.

``Guard.close`` runs each device's ``close`` once, in reverse order of opening: when the run
ends (``Setup.close``), at interpreter exit (a fault, an exception, Ctrl-C), or on SIGTERM
or SIGHUP — turned into ``SystemExit`` in the main thread, so every ``finally`` runs before
the devices close. While the loop runs it handles these signals itself (its ending ramps the
force to zero, ``dualtip.supervisor.tick.ending``), and the devices close after it.
"""

from __future__ import annotations

import atexit
import logging
import signal
import threading
from collections.abc import Callable

__all__ = ["Guard"]

log = logging.getLogger("dualtip.devices")
SIGNALS = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP") if hasattr(signal, name))


class Guard:
    """Owns the close functions of the devices opened for one rig."""

    def __init__(self):
        self._closers: list[Callable[[], None]] = []
        self._previous: dict[int, object] = {}
        self.closed = False
        atexit.register(self.close)
        if threading.current_thread() is threading.main_thread():
            for signum in SIGNALS:
                self._previous[signum] = signal.signal(signum, self._on_signal)

    def add(self, close: Callable[[], None] | None) -> None:
        if close is not None:
            self._closers.append(close)

    def close(self) -> None:
        """Close every device (once), newest first; restore the signal handlers."""
        if self.closed:
            return
        self.closed = True
        atexit.unregister(self.close)
        for close in reversed(self._closers):
            try:
                close()
            except Exception:  # one device failing to close must not stop the rest
                log.exception("closing a device failed")
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()

    def _on_signal(self, signum: int, frame) -> None:
        raise SystemExit(128 + signum)
