"""``dualtip run … --operator human --view`` in a real browser (the system's Chromium, by
Playwright): a page without the token is view-only and its commands are refused; a dropped
controlling page holds the rig until one returns; a person aligns Tip I from the keyboard
until it touches the sphere; the jog buttons move the chosen tip (refused from a view-only
page). No sleeps: every step waits for what the page shows, with a
timeout. Skipped like tests/test_view_browser.py when viser, Playwright or Chromium is
missing (and failing on CI)."""

from __future__ import annotations

import re
import signal

import pytest
from test_view_browser import (  # noqa: F401  (browser: the shared Chromium fixture)
    PICK_PLACE,
    ROOT,
    Served,
    _free_port,
    _listening,
    browser,
)

VIEWPORT = {"width": 900, "height": 700}
PHASE = """(want) => { const strong = Array.from(document.querySelectorAll('strong'))
  .find((e) => e.textContent === 'Phase:');
  return strong && strong.nextSibling && strong.nextSibling.textContent.trim() === want; }"""
"""True once the panel's phase is ``want``."""
FORCE_X = """() => { const strong = Array.from(document.querySelectorAll('strong'))
  .find((e) => e.textContent === 'Haptic force (N):');
  const m = strong && /Fx ([-+][0-9.]+)/.exec(strong.nextSibling.textContent);
  return m ? parseFloat(m[1]) : NaN; }"""
"""The haptic force's x value the panel shows (N)."""
BAR_X = """() => { const bar = document.querySelector('[data-dualtip-bar="x"]');
  if (!bar) return null; const fill = bar.querySelector('.dualtip-bar-fill');
  return {value: parseFloat(bar.dataset.value), fraction: parseFloat(bar.dataset.fraction),
          left: parseFloat(fill.style.left), width: parseFloat(fill.style.width),
          text: bar.textContent}; }"""
"""The x bar of the haptic force as the page holds it: its value (N), its fraction of the
clamp, where its fill starts and how wide it is (% of the track: the middle is zero)."""
FIELD_HOLDS_NO_KEY = """() => { let box = Array.from(document.querySelectorAll('label'))
  .find((l) => l.textContent === 'keys held');
  while (box && !box.querySelector('input')) box = box.parentElement;
  const value = box ? box.querySelector('input').value : '';
  return value.startsWith('#') || value.startsWith(' #'); }"""
"""True once the page's keys field reports no key held (only the report's number)."""
NODE = """(name) => Array.from(document.querySelectorAll('[data-scene-node]'))
  .some((e) => e.dataset.sceneNode === name)"""


def _serve(*extra: str) -> tuple[Served, str]:
    """A human-operated run with its view; it ends when the test ends it (the limit is far:
    simulated time runs at the wall's pace, paused too, however slow the machine)."""
    port = _free_port()
    served = Served(str(PICK_PLACE), "--operator", "human", "--view", "--port", str(port),
                    "--max-time", "3600", "--json", *extra)
    url = served.wait_for("dualtip: view: http").split("view: ", 1)[1].strip()
    return served, url


def _end(served: Served) -> int:
    """Ctrl-C the run, then the lingering page; the exit status."""
    served.process.send_signal(signal.SIGINT)
    served.wait_for("the page stays up")
    served.process.send_signal(signal.SIGINT)
    served.process.communicate(timeout=30)
    return served.process.returncode


def _phase(page, want: str, timeout: float = 30000) -> None:
    page.wait_for_function(PHASE, arg=want, timeout=timeout)


@pytest.fixture(scope="module")
def human_run():
    served, url = _serve()
    try:
        yield served, url
        _end(served)
    finally:
        served.kill()


def test_the_url_carries_the_token_and_the_page_is_local_only(human_run):
    _, url = human_run
    port = int(re.search(r":(\d+)/", url).group(1))
    assert re.fullmatch(rf"http://127\.0\.0\.1:{port}/\?token=[A-Za-z0-9_-]{{20,}}", url)
    assert _listening(port) == ["0100007F"]


def test_a_page_without_the_token_is_view_only_and_its_commands_are_refused(
        human_run, browser):  # noqa: F811  (the fixture)
    _, url = human_run
    page = browser.new_page(viewport=VIEWPORT)
    try:
        page.goto(url.split("?")[0])
        page.get_by_text("View-only:").wait_for(timeout=30000)
        _phase(page, "paused")  # nobody controls: the run waits, held
        page.get_by_role("button", name="Abort").click()
        page.get_by_text("Abort refused: this page is view-only").wait_for(timeout=10000)
        page.get_by_role("button", name="Resume").click()
        page.get_by_text("Resume refused: this page is view-only").wait_for(timeout=10000)
        _phase(page, "paused")  # neither the abort nor the resume reached the run
    finally:
        page.close()


def test_a_dropped_controlling_page_holds_the_rig_until_one_returns(
        human_run, browser):  # noqa: F811
    _, url = human_run
    watcher = browser.new_page(viewport=VIEWPORT)
    controller = browser.new_page(viewport=VIEWPORT)
    try:
        watcher.goto(url.split("?")[0])
        controller.goto(url)
        controller.get_by_text("this page operates the run").wait_for(timeout=30000)
        _phase(watcher, "task1.coarse.place")  # a controlling page: the run goes on
        controller.close()  # the connection drops
        _phase(watcher, "paused", timeout=10000)
        assert watcher.evaluate(FORCE_X) == 0.0
        again = browser.new_page(viewport=VIEWPORT)
        again.goto(url)
        _phase(watcher, "task1.coarse.place")  # resumed once a controlling page returned
        again.close()
        _phase(watcher, "paused", timeout=10000)
    finally:
        watcher.close()
        if not controller.is_closed():
            controller.close()


def test_the_jog_buttons_move_the_chosen_tip_by_the_chosen_step(
        human_run, browser):  # noqa: F811
    """While the tips are placed, *Tip II (knobs)* and *2 µm* under jog, then *Jog −x*: the
    run's operator turns the manual stage's knobs and the page says so; from a page without
    the token the same click is refused."""
    _, url = human_run
    viewer = browser.new_page(viewport=VIEWPORT)
    controller = browser.new_page(viewport=VIEWPORT)
    try:
        viewer.goto(url.split("?")[0])
        viewer.get_by_text("View-only:").wait_for(timeout=30000)
        viewer.get_by_role("button", name="Jog −x").click()
        viewer.get_by_text("Jog −x refused: this page is view-only").wait_for(timeout=10000)
        controller.goto(url)
        controller.get_by_text("this page operates the run").wait_for(timeout=30000)
        _phase(controller, "task1.coarse.place")
        controller.get_by_role("combobox", name="jog", exact=True).click()
        controller.get_by_role("option", name="Tip II (knobs)", exact=True).click()
        controller.get_by_role("combobox", name="jog step").click()
        controller.get_by_role("option", name="2 µm", exact=True).click()
        controller.get_by_role("button", name="Jog −x").click()
        controller.get_by_text("sent: Jog −x Tip II 2 µm").wait_for(timeout=10000)
        controller.get_by_text("Tip II jogged -2 µm along x (the manual stage's knobs)") \
            .first.wait_for(timeout=10000)
    finally:
        viewer.close()
        controller.close()


def _quick_rig(tmp_path) -> str:
    """The rig's configuration with the substrate detection's approach 3× as fast: the
    automations before the alignment take 4 s instead of 7 s of the test's wall time."""
    text = (ROOT / "config" / "rig.yaml").read_text()
    for slow, quick in (("approach_speed: 2 um/s", "approach_speed: 6 um/s"),
                        ("curve_speed: 0.5 um/s", "curve_speed: 1.5 um/s")):
        assert slow in text
        text = text.replace(slow, quick)
    path = tmp_path / "rig.yaml"
    path.write_text(text)
    return str(path)


def test_a_person_aligns_tip_I_from_the_keyboard_until_it_touches(
        browser, tmp_path):  # noqa: F811
    served, url = _serve("--config", _quick_rig(tmp_path))
    page = browser.new_page(viewport=VIEWPORT)
    try:
        page.goto(url)
        page.get_by_text("this page operates the run").wait_for(timeout=30000)
        _phase(page, "task1.coarse.place")
        page.get_by_role("button", name="Place the tips (microscope)").click()
        page.get_by_text("the tips are beside the sphere").wait_for(timeout=15000)
        page.get_by_role("button", name="Confirm").click()
        _phase(page, "task1.alignI.explore", timeout=30000)  # the tips' heights are set
        assert abs(page.evaluate(FORCE_X)) < 0.05  # free: no force far from the sphere
        page.get_by_role("combobox", name="key speed").click()
        page.get_by_role("option", name="2 µm/s", exact=True).click()
        page.keyboard.down("KeyL")  # +x: Tip I towards the sphere
        page.wait_for_function(NODE, arg="/contact_points", timeout=20000)
        page.keyboard.up("KeyL")
        force, bar = page.evaluate(FORCE_X), page.evaluate(BAR_X)
        print(f"\nview: Tip I touched s1 from the keyboard; Fx {force:+.3f} N, its bar "
              f"{bar['fraction']:+.3f} of the clamp")
        assert force < -0.2  # Eq. 3 from the measured amplitude: repulsive, away from s1
        assert bar["value"] < -0.2 and bar["fraction"] < -0.2 / 3.0  # the bar agrees
        assert bar["left"] + bar["width"] == pytest.approx(50.0, abs=0.02)  # left of zero
        assert f"{bar['value']:+.3f} N" in bar["text"]
        page.wait_for_function(FIELD_HOLDS_NO_KEY, timeout=5000)  # released: no key held
        _phase(page, "task1.alignI.explore")
    finally:
        page.close()
        served.kill()
