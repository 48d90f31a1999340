"""What a page of the view received, decoded from its websocket in the browser test.

viser sends each window of messages as one binary websocket frame: two little-endian
uint64 (the msgpack's size, then its zstd-compressed size), the compressed msgpack
``{"messages": [...]}`` (each message a dict with its ``type``), then raw array buffers.
``Received(page)`` listens to the page's websocket (Playwright's ``framereceived``: what
the browser received) and keeps each message with the wall time it arrived.
"""

from __future__ import annotations

import re
import threading
import time

import msgspec
import zstandard

TIME = re.compile(r"\*\*Time:\*\* ([0-9.]+) s")
"""The panel's time, as the status markdown spells it."""


class Received:
    """The messages the page's websocket received: ``(wall s, message dict)``."""

    def __init__(self, page):
        self.messages: list[tuple[float, dict]] = []
        self.sockets: list = []
        """The page's websockets, in the order they opened."""
        self._lock = threading.Lock()
        self._unzip = zstandard.ZstdDecompressor()
        self._page = page
        page.on("websocket", self._opened)

    def _opened(self, ws) -> None:
        self.sockets.append(ws)
        ws.on("framereceived", self._frame)

    def until(self, condition, timeout: float, what: str):
        """``condition()``'s value once true, checked again after each frame the page
        receives on its newest websocket (only a frame can change what was received; a page
        that reconnects receives on the new one); an AssertionError naming ``what`` if
        ``timeout`` s pass first."""
        from playwright.sync_api import TimeoutError as PlaywrightTimeout

        deadline = time.monotonic() + timeout
        while not (value := condition()):
            left_ms = (deadline - time.monotonic()) * 1000.0
            try:
                if left_ms <= 0:
                    raise PlaywrightTimeout("deadline")
                if self.sockets:
                    self.sockets[-1].wait_for_event("framereceived", timeout=left_ms)
                else:
                    self._page.wait_for_event("websocket", timeout=left_ms)
            except PlaywrightTimeout:
                raise AssertionError(f"timed out waiting for {what}") from None
        return value

    def _frame(self, payload) -> None:
        if isinstance(payload, str):
            return
        size = int.from_bytes(payload[:8], "little")
        packed = int.from_bytes(payload[8:16], "little")
        inner = self._unzip.decompress(payload[16:16 + packed], max_output_size=size)
        now = time.monotonic()
        with self._lock:
            self.messages += [(now, m) for m in msgspec.msgpack.decode(inner)["messages"]]

    def _since(self, since: float) -> list[tuple[float, dict]]:
        with self._lock:
            return [(w, m) for w, m in self.messages if w >= since]

    def panel_times(self, since: float = 0.0) -> list[float]:
        """The distinct times (s) of the panel's status received since wall ``since``."""
        times = []
        for _, m in self._since(since):
            if m["type"] == "GuiUpdateMessage":
                found = TIME.search(str(m.get("updates", {}).get("_markdown", "")))
                if found:
                    times.append(float(found.group(1)))
        return sorted(set(times))

    def position(self, name: str) -> tuple[float, float, float] | None:
        """The last position received for scene node ``name`` (scene units, µm)."""
        for _, m in reversed(self._since(0.0)):
            if m["type"] == "SetPositionMessage" and m["name"] == name:
                return tuple(m["position"])
        return None
