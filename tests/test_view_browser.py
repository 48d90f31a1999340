"""The live view in a real browser: ``dualtip run … --view`` serves the page on 127.0.0.1 and
headless Chromium (the system's, launched by Playwright with ``executable_path``) shows the
run's scene and panel.

Asserts on the page, not on pixels: the scene tree the page holds (viser's client lists its
nodes with ``data-scene-node``; a label's props hold its text), the panel's phase, the time
it updates live. Skipped, with the reason, when viser, Playwright or Chromium is missing on
a developer's machine; on CI (``CI`` set) a missing one fails: ``.ci/run`` installs them.
"""

from __future__ import annotations

import json
import os
import queue
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PICK_PLACE = ROOT / "protocols" / "pick_place.yaml"
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                  "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync"]
LIVE_SECONDS = 15.0
"""Simulated (and, at --speed 1, wall) seconds the run lasts."""
MIN_UPDATES = 3
"""Distinct times the page must show, and panel updates its websocket must receive, in the
watched window to count as live (the rates are printed: the view sends 40 a second; a page
rendered in software on two shared cores drew 8–21 and received 17–29 of them at a load of
3.6–9.8, benchmarks/README.md). A count, not a rate: how many a machine draws depends on
its speed and load; a broken or stalled view shows none."""


def _missing(reason: str):
    if os.environ.get("CI"):
        pytest.fail(f"{reason}: .ci/run must provide it")
    pytest.skip(reason)


def _chromium() -> str:
    for name in (os.environ.get("DUALTIP_CHROMIUM"), "chromium", "chromium-browser"):
        path = name and shutil.which(name)
        if path:
            return path
    _missing("no Chromium on this machine (apt-get install chromium)")
    raise AssertionError  # unreachable: _missing raises


@pytest.fixture(scope="module")
def browser():
    try:
        import viser  # noqa: F401
        from playwright.sync_api import sync_playwright
    except ImportError as exc:
        _missing(f"the extra 'viewtest' is not installed ({exc.name} missing)")
    executable = _chromium()
    with sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=executable, args=CHROMIUM_FLAGS)
        yield chromium
        chromium.close()


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _listening(port: int) -> list[str]:
    """Local addresses (hex, as /proc/net/tcp{,6} spell them) listening on ``port``."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with open(table) as rows:
            for row in list(rows)[1:]:
                local, state = row.split()[1], row.split()[3]
                address, _, hexport = local.partition(":")
                if state == "0A" and int(hexport, 16) == port:
                    found.append(address)
    return found


class Served:
    """``dualtip run`` (or ``command``) in a child process, its stderr read line by line."""

    def __init__(self, *args: str, command: str = "run"):
        self.process = subprocess.Popen(
            [sys.executable, "-m", "dualtip.supervisor.cli.main", command, *args],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
        self.lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.process.stderr:
            self.lines.put(line)

    def wait_for(self, text: str, timeout: float = 60.0) -> str:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                line = self.lines.get(timeout=0.2)
            except queue.Empty:
                if self.process.poll() is not None:
                    break
                continue
            if text in line:
                return line
        raise AssertionError(f"dualtip never said {text!r}")

    def stop(self) -> tuple[int, str]:
        """Ctrl-C; the exit status and stdout."""
        self.process.send_signal(signal.SIGINT)
        out, _ = self.process.communicate(timeout=30)
        return self.process.returncode, out

    def kill(self):
        if self.process.poll() is None:
            self.process.kill()
            self.process.communicate()


TEXT = """() => { const out = []; const walk = document.createTreeWalker(document.body,
  NodeFilter.SHOW_TEXT); let node; while ((node = walk.nextNode())) { const t =
  node.textContent.trim(); if (t) out.push(t); } return out; }"""


UPDATES = """(ms) => new Promise((done) => {
  const times = new Set();
  const read = () => { const strong = Array.from(document.querySelectorAll('strong'))
    .find((e) => e.textContent === 'Time:');
    if (strong) times.add(parseFloat(strong.nextSibling.textContent)); };
  const watch = new MutationObserver(read);
  watch.observe(document.body, {subtree: true, childList: true, characterData: true});
  const start = performance.now();
  setTimeout(() => { watch.disconnect(); done({times: Array.from(times).sort((a, b) => a - b),
    span: (performance.now() - start) / 1000}); }, ms);
})"""
"""The distinct times the panel showed during ``ms`` of the page's time, sorted (s), and the
page's own measure of how long it watched (``span``, s: longer than ``ms`` when the page
was held up)."""


def _after(texts: list[str], key: str) -> str:
    return texts[texts.index(key) + 1] if key in texts else ""


def test_the_page_shows_the_run_live_and_its_final_scene(browser):
    port = _free_port()
    served = Served(str(PICK_PLACE), "--view", "--port", str(port), "--speed", "1",
                    "--max-time", str(LIVE_SECONDS), "--show-truth", "--json")
    try:
        url = served.wait_for("dualtip: view: http").split("view: ", 1)[1].strip()
        assert url == f"http://127.0.0.1:{port}/"
        assert _listening(port) == ["0100007F"]  # 127.0.0.1 only
        from view_wire import Received

        page = browser.new_page(viewport={"width": 480, "height": 320})
        received = Received(page)
        page.goto(url)
        page.get_by_text("Phase:").wait_for(timeout=30000)

        # live: the panel's time follows the simulated run at the wall's pace
        since = time.monotonic()
        watched = page.evaluate(UPDATES, 2000)
        seen, span = watched["times"], watched["span"]
        arrived = received.panel_times(since)
        receipt = len(arrived) / (time.monotonic() - since)
        assert len(arrived) >= MIN_UPDATES and len(seen) >= MIN_UPDATES, (arrived, seen)
        print(f"\nview: the page received {receipt:.1f} updates a second and its time changed "
              f"{len(seen) / span:.1f} times a second ({seen[0]:.3f}–{seen[-1]:.3f} s "
              f"simulated in {span:.2f} s)")
        assert seen[-1] - seen[0] <= span + 0.5  # paced: no faster than the wall

        served.wait_for("the page stays up")
        page.get_by_text("The run stopped:").wait_for(timeout=30000)  # the last frame
        texts = page.evaluate(TEXT)
        status, out = served.stop()
        summary = json.loads(out.strip().splitlines()[-1])
        assert _after(texts, "Phase:") == summary["final_state"]
        assert summary["reason"] in texts[texts.index("The run stopped:") + 1]

        # the scene holds the sphere, its label (with its id) and the truth's ghost
        tree = {page.evaluate("e => e.dataset.sceneNode", e)
                for e in page.query_selector_all("[data-scene-node]")}
        assert {"/spheres", "/labels", "/halos", "/tips", "/truth", "/substrate"} <= tree
        page.locator('[data-scene-node="/labels"]').dispatch_event("click")
        label = page.locator('[data-scene-node="/labels/s1"]')
        label.wait_for(state="attached", timeout=10000)
        page.get_by_label("Edit props for /labels/s1").dispatch_event("click")
        page.locator('[role="dialog"]').first.wait_for(state="attached", timeout=10000)
        values = page.evaluate("() => Array.from(document.querySelectorAll("
                               "'[role=dialog] input')).map(e => e.value)")
        assert '"s1"' in values
        assert status == 1  # the time limit ended the run before it finished
    finally:
        served.kill()
