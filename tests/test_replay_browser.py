"""``dualtip view RECORDING.h5`` in a real browser: the page's timeline jumps to an event
and the scene's sphere node moves to where the recording has it then.

Headless Chromium (the system's) with Playwright, as ``tests/test_view_browser.py`` (its
``browser`` fixture: skipped with the reason without viser, Playwright or Chromium, failing
on CI). The node's position is the one the page received (``view_wire``).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from dualtip.supervisor.view.replay import Replay
from dualtip.supervisor.view.scene import UM
from test_view_browser import Served, _free_port, browser  # noqa: F401  (the fixture)

ROOT = Path(__file__).resolve().parents[1]


def test_the_timeline_jumps_to_an_event_and_the_sphere_moves(browser, recorded_pick_place):  # noqa: F811
    from view_wire import Received

    replay = Replay(recorded_pick_place)
    label, t_jump = replay.jumps()[-1]  # the last event: s1 placed, the run done
    expected = tuple(c * UM for c in replay.snapshot(t_jump).spheres[0].centre)
    start = tuple(c * UM for c in replay.snapshot(replay.start).spheres[0].centre)
    replay.close()
    assert math.dist(expected, start) > 1.0  # µm: the jump must move it

    viewing = Served(str(recorded_pick_place), "--port", str(_free_port()), command="view")
    try:
        url = viewing.wait_for("dualtip: view: http").split("view: ", 1)[1].split()[0]
        page = browser.new_page(viewport={"width": 900, "height": 600})
        received = Received(page)
        page.goto(url)
        page.get_by_text("Phase:").wait_for(timeout=30000)
        received.until(lambda: received.position("/spheres/s1"), 30, "the sphere node")
        assert math.dist(received.position("/spheres/s1"), start) < 1e-3

        page.get_by_label("Jump to event").click()
        page.get_by_role("option", name=label).click()
        received.until(lambda: round(t_jump, 3) in received.panel_times(), 30,
              f"the panel at {t_jump:.3f} s")
        received.until(lambda: math.dist(received.position("/spheres/s1"), expected) < 1e-3, 30,
              "the sphere node at its recorded place")
        page.get_by_text("Phase:").locator("xpath=..").get_by_text("done").wait_for(
            timeout=30000)
        shots = os.environ.get("DUALTIP_SCREENSHOTS")
        if shots:
            page.screenshot(path=str(Path(shots) / "view-replay.png"))
    finally:
        viewing.kill()
