"""A process driven through a pseudo-terminal, as a person at a terminal would drive it.

Every wait is bounded and waits for output (``select`` with a deadline), never a fixed sleep.
"""

from __future__ import annotations

import fcntl
import os
import re
import select
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CODE = "import sys; from dualtip.supervisor.cli.main import main; sys.exit(main(sys.argv[1:]))"
ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]|\x1b[()][A-Z0-9]|\x1b[=>]|\r")


def plain(text: str) -> str:
    """``text`` without terminal escape sequences and carriage returns."""
    return ANSI.sub("", text)


def _pty(columns: int, rows: int) -> tuple[int, int]:
    controller, terminal = os.openpty()
    fcntl.ioctl(terminal, termios.TIOCSWINSZ, struct.pack("HHHH", rows, columns, 0, 0))
    return controller, terminal


def _env(**extra: str) -> dict[str, str]:
    return {"PATH": "/usr/bin:/bin", "PYTHONPATH": str(ROOT), "TERM": "xterm",
            "HOME": os.environ.get("HOME", "/tmp"), "INPUTRC": "/dev/null", **extra}


def _controlling_terminal() -> None:
    """In the child: a session of its own whose controlling terminal is the pty on stdin,
    so Ctrl-C typed there is a SIGINT, as in a shell."""
    os.setsid()
    fcntl.ioctl(0, termios.TIOCSCTTY, 0)


class Terminal:
    """``dualtip ARGV`` with stdin, stdout and stderr on one pseudo-terminal."""

    def __init__(self, *argv: str, columns: int = 100, rows: int = 40):
        self.controller, terminal = _pty(columns, rows)
        self.process = subprocess.Popen([sys.executable, "-c", CODE, *argv], stdin=terminal,
                                        stdout=terminal, stderr=terminal, cwd=ROOT, env=_env(),
                                        preexec_fn=_controlling_terminal)
        os.close(terminal)
        self.output = ""
        self.seen = 0

    def expect(self, text: str, timeout: float = 60.0) -> str:
        """Wait until ``text`` appears in the (plain) output after what was already matched;
        return the plain output up to and including it."""
        deadline = time.monotonic() + timeout
        while True:
            found = plain(self.output).find(text, self.seen)
            if found >= 0:
                start, self.seen = self.seen, found + len(text)
                return plain(self.output)[start:self.seen]
            left = deadline - time.monotonic()
            if left <= 0 or not self._read(left):
                raise AssertionError(f"{text!r} not seen; output so far:\n"
                                     f"{plain(self.output)[-3000:]}")

    def send(self, data: str | bytes) -> None:
        os.write(self.controller, data.encode() if isinstance(data, str) else data)

    def close(self, timeout: float = 60.0) -> int:
        """Read to the end of output; the exit status."""
        deadline = time.monotonic() + timeout
        while self._read(max(0.0, deadline - time.monotonic())):
            pass
        os.close(self.controller)
        return self.process.wait(timeout=max(1.0, deadline - time.monotonic()))

    def _read(self, timeout: float) -> bool:
        """Read what is there within ``timeout`` s; False at end of output or time out."""
        ready, _, _ = select.select([self.controller], [], [], timeout)
        if not ready:
            return False
        try:
            chunk = os.read(self.controller, 65536)
        except OSError:  # EIO: the process closed the terminal
            return False
        self.output += chunk.decode(errors="replace")
        return bool(chunk)


def run_with_terminal_stderr(*argv: str, timeout: float = 120.0) -> tuple[int, str, str]:
    """``dualtip ARGV`` with stderr on a pseudo-terminal and stdout on a pipe (as
    ``dualtip … --json | jq`` in a terminal): exit status, stdout, plain stderr."""
    controller, terminal = _pty(100, 40)
    process = subprocess.Popen([sys.executable, "-c", CODE, *argv], stdin=subprocess.DEVNULL,
                               stdout=subprocess.PIPE, stderr=terminal, cwd=ROOT, env=_env())
    os.close(terminal)
    out, err = b"", b""
    open_fds = {process.stdout.fileno(), controller}
    deadline = time.monotonic() + timeout
    while open_fds and time.monotonic() < deadline:
        ready, _, _ = select.select(list(open_fds), [], [], deadline - time.monotonic())
        for fd in ready:
            try:
                chunk = os.read(fd, 65536)
            except OSError:
                chunk = b""
            if not chunk:
                open_fds.discard(fd)
            elif fd == controller:
                err += chunk
            else:
                out += chunk
    os.close(controller)
    status = process.wait(timeout=10)
    process.stdout.close()
    return status, out.decode(), plain(err.decode(errors="replace"))
