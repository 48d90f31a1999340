"""A scripted person at the page of ``dualtip run … --operator human --view``, without a
browser: the simulated operator's skills (``dualtip.plugins.sim.operator``), fed only what the
page shows and acting only through the page's desk (``dualtip.supervisor.view.operator.Desk``).

What the person sees is the view's snapshot (``dualtip.supervisor.view.snapshot.Sampler``,
the data the page draws and prints in its panel): the phase and prompt, the scene estimate,
both tips where the page draws them, the target, the haptic force and the tips' forces, and
the operator panel's note. Of the simulated operator, the microscope and the screen are
replaced by what the page shows:

- ``PageScreen``: the supervisor's ``Screen`` (the selected force, the task's sphere as
  estimated, the target, the carried sphere's lift) computed from the snapshot;
- ``PageMicroscope``: where a sphere and a tip are, from the page's scene: the estimate, the
  tips as drawn. Tip II is not drawn until its first contact registers its frame; until then
  the person reckons it from what the page showed: the tips were placed symmetrically about
  the sphere (Tip II where Tip I is, mirrored about the sphere's centre), and since then it
  has stayed put in the lab while the nanostage moved the sample, exactly as far as the page
  shows Tip I (which rides on the motorized stage) moving against the sample, plus its own
  jogs;
- ``PageHands``: the coarse stages moved by the page's jog buttons (the jog step's choices
  only: a move is made of 5, 2, 1 and 0.5 µm steps), and the tips placed in coarse
  positioning by the page's *Place the tips (microscope)* (the page's own look through the
  microscope) instead of by the simulated operator's own look.

The hand is the simulated operator's, on a handle of its own that the person moves as they
would a haptic device, with the force the page shows applied to it (a person following the
arrow and the values); the handle's position goes to the desk each tick as the gizmo's drag.
Commands go to the desk as button presses. Nothing of the simulator's truth, the world or the
supervisor's internals beyond the page's snapshot reaches the person.

Lengths in m, forces in N, time in s.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

from dualtip.plugins.sim.config import SimConfig
from dualtip.plugins.sim.handle import SimHandle
from dualtip.plugins.sim.operator import BEHAVIOURS, SimOperator, register
from dualtip.plugins.sim.operator.core import Behaviour
from dualtip.plugins.sim.streams import OPERATOR, seeded
from dualtip.supervisor.inputs.rig_config import load_model
from dualtip.supervisor.view.operator import JOG_STEPS, PLACE
from dualtip.supervisor.view.snapshot import Sampler, Snapshot

__all__ = ["PAGE", "PageClock", "PageHands", "PageMicroscope", "PagePerson", "PageScreen"]

PAGE = 7
"""The person's page (a viser client id)."""
PLACED = "the tips are beside the sphere"
"""The start of the note the page shows once the microscope's placing is done."""
LOOK = 1.0 / 30.0
"""s: how often the person looks at the page (the page's rate, ``--view``'s default)."""
SUM = ("grasp", "pickplace", "release")
"""Groups whose feedback is the sum of both photodiodes (SPEC §2 steps 4–6)."""


class PageScreen:
    """The supervisor's ``Screen`` as the page shows it (the person's latest snapshot)."""

    def __init__(self, person: PagePerson):
        self._person = person

    @property
    def _snap(self) -> Snapshot:
        return self._person.snap

    @property
    def force(self) -> float:
        """The selected force (N): the tip's in its alignment and push, the sum of both in the
        grip and after (the page shows both tips' forces)."""
        snap = self._snap
        f_I, f_II = snap.tip_force
        if snap.group in SUM:
            return f_I + f_II
        return f_II if snap.group == "alignII" else f_I

    @property
    def sphere(self) -> tuple[float, float, float] | None:
        """The task's sphere as the page draws it (its estimate), None between tasks."""
        snap = self._snap
        if not 0 <= snap.task < len(snap.tasks):
            return None
        name = snap.tasks[snap.task].sphere
        return next((s.centre for s in snap.spheres if s.id == name), None)

    @property
    def target(self) -> tuple[float, float, float] | None:
        return self._snap.target

    @property
    def tip_z(self) -> float:
        """The carried sphere's lift above where it was gripped (m): its drawn centre's z
        against the one the page showed at the grip."""
        sphere, gripped = self.sphere, self._person.memory.get("gripped_z")
        if sphere is None or gripped is None:
            return 0.0
        return sphere[2] - gripped


class PageMicroscope:
    """Where things are, as the page shows them (``frames`` is ignored: the page's scene is
    not a noisy look)."""

    def __init__(self, person: PagePerson):
        self._person = person

    def sphere(self, sphere_id: str, frames: int = 1) -> tuple[float, float, float]:
        return next(s.centre for s in self._person.snap.spheres if s.id == sphere_id)

    def tip(self, name: str, frames: int = 1) -> tuple[float, float, float]:
        person = self._person
        drawn = person.snap.tips.get(name)
        if drawn is not None:
            return drawn
        return person.reckoned_tip_II()

    def top_up(self) -> None:
        """Nothing to draw ahead: the page's scene is not a noisy look."""


class PageHands:
    """The page's jog buttons (``dualtip.plugins.sim.rig.Controls``' interface);
    ``coarse_clearance`` and ``coarse_height`` (m) are the person's habits of placing."""

    def __init__(self, person: PagePerson, sim: SimConfig):
        self._person = person
        self.coarse_clearance = sim.coarse_clearance
        self.coarse_height = sim.coarse_height

    def move_tip(self, name: str, dx: float, dy: float, dz: float) -> None:
        """Jog Tip ``name`` by about (dx, dy, dz) in the jog step's choices."""
        person = self._person
        for axis, distance in enumerate((dx, dy, dz)):
            for step in steps(distance):
                refused = person.desk.jog(PAGE, name, axis, step)
                assert refused is None, refused
                person.jogged[name][axis] += step
                person.jogs.append((person.snap.state, name, axis, step))


def steps(distance: float) -> list[float]:
    """``distance`` (m) as jog steps of ``JOG_STEPS``, largest first, to the smallest step."""
    smallest = min(JOG_STEPS)
    left = round(abs(distance) / smallest) * smallest
    out = []
    for step in sorted(JOG_STEPS, reverse=True):
        while left >= step - 1e-12:
            out.append(math.copysign(step, distance))
            left -= step
    return out


class PlaceByPage(Behaviour):
    """Coarse positioning from the page: press *Place the tips (microscope)*, wait for the
    note to say they are placed, then confirm."""

    def start(self, op: SimOperator) -> None:
        super().start(op)
        op.press(PLACE)
        self.confirmed = False

    def step(self, op: SimOperator, dt: float) -> None:
        if self.confirmed or not op.person.desk.note.startswith(PLACED):
            return
        op.press("confirm")
        self.confirmed = True


class _Operator(SimOperator):
    """The simulated operator with the page's coarse positioning."""

    person: PagePerson

    def show(self, state: str, prompt: str, display=None) -> None:
        super().show(state, prompt, display)
        if self.phase in ("coarse.place", "coarseI.place") \
                and type(self._behaviour) is BEHAVIOURS[self.phase]:
            self._behaviour = PlaceByPage()


class PagePerson:
    """The scripted person: ``step(dt)`` once a tick (``PageClock``) looks at the page every
    ``look`` s (a snapshot), moves the hand, presses what the hand's behaviour pressed, and
    drags the gizmo to the handle. ``run`` is a prepared ``--operator human`` run whose
    ``desk`` this person's page controls (the token is offered as the page's script does)."""

    def __init__(self, run: Any, desk: Any, *, look: float = LOOK, feel: bool = True,
                 witness: Callable[[PagePerson], None] | None = None):
        self.run, self.desk, self.look, self.feel = run, desk, look, feel
        self.witness = witness
        """Called after each look (a test's check of what the person saw), or None."""
        loaded = run.loaded
        rig = loaded.rig
        sim = load_model(SimConfig, loaded.sim_path)
        protocol = loaded.protocol
        register()
        self.sampler = Sampler(run)
        self.snap = Snapshot()
        self.hand = SimHandle(mass=sim.handle.mass, damping=sim.handle.damping,
                              workspace=rig.haptic.workspace,
                              force_limit=rig.haptic.force_limit)
        self.memory: dict[str, Any] = {}
        self.jogged = {"I": [0.0, 0.0, 0.0], "II": [0.0, 0.0, 0.0]}
        self._placement: dict[str, tuple[float, float, float]] = {}
        scene = {s.id: {"position": tuple(s.position), "radius": s.radius}
                 for s in protocol.scene.spheres}
        self.op = _Operator(
            handle=self.hand, microscope=PageMicroscope(self), controls=PageHands(self, sim),
            tasks=[t.model_dump() for t in protocol.tasks], scene=scene, habits=sim.operator,
            alpha_d=rig.haptic.alpha_d, rng=seeded(run.seed + 1, OPERATOR))
        self.op.person = self
        self.screen = PageScreen(self)
        self._since = math.inf
        self._shown = ("", "")
        self.presses: list[tuple[float, str]] = []
        """(t s as the page showed it, command) of each button pressed."""
        self.jogs: list[tuple[str, str, int, float]] = []
        """(state shown, tip, axis, step m) of each jog button pressed."""
        assert desk.access.offer(PAGE, desk.access.token)

    # -- what the person remembers of the page ------------------------------------------------

    def placed(self, sphere: str) -> None:
        """The tips were placed beside ``sphere`` and Tip I's alignment begins: remember Tip I
        and the sphere as drawn, Tip II mirrored about the sphere, and count jogs afresh.
        Not at the placing itself: until the substrate detection drives the motorized stage,
        the page draws Tip I at the supervisor's last set-point of it, not where the jog box
        took it (docs/view.md, "Not yet"); nothing moves the sample in x–y in between."""
        tip_I = self.snap.tips["I"]
        centre = PageMicroscope(self).sphere(sphere)
        self._placement = {"I": tip_I,
                           "II": (2.0 * centre[0] - tip_I[0], tip_I[1], tip_I[2])}
        self.jogged = {"I": [0.0, 0.0, 0.0], "II": [0.0, 0.0, 0.0]}

    def reckoned_tip_II(self) -> tuple[float, float, float]:
        """Where Tip II is while the page does not draw it: where it was placed, moved
        against the sample as far as the page shows Tip I moved (less Tip I's jogs), plus
        Tip II's jogs."""
        now, placed = self.snap.tips["I"], self._placement
        tip_II = placed["II"]
        return tuple(tip_II[a] + (now[a] - placed["I"][a] - self.jogged["I"][a])
                     + self.jogged["II"][a] for a in range(3))

    # -- each tick ------------------------------------------------------------------------

    def step(self, dt: float) -> None:
        self._since += dt
        if self._since >= self.look - 1e-12:
            self._since = 0.0
            self.snap = self.sampler()
            self._perceive()
        self.hand.apply_force(*self._felt())
        op = self.op
        op.step(dt)
        op.take_pressed()  # what reaches the run is what the desk passes on
        while (command := op.poll()) is not None:
            refused = self.desk.press(PAGE, command)
            assert refused is None, refused
            self.presses.append((self.snap.t, command))
        refused = self.desk.drag(PAGE, self.hand.position())
        assert refused is None, refused

    def _felt(self) -> tuple[float, float, float]:
        """The haptic force the page shows (``Snapshot.haptic_force``: the force the loop
        applied to the handle, N), as of the last look, or of this tick when ``feel``."""
        if self.feel:
            return tuple(self.run.loop.applied)
        return self.snap.haptic_force

    def _perceive(self) -> None:
        snap = self.snap
        shown = (snap.state, snap.prompt)
        if shown != self._shown:
            if snap.group == "alignI" and snap.leaf == "explore" \
                    and self._shown[0] != snap.state:
                self.placed(snap.tasks[snap.task].sphere)
            self._shown = shown
            self.op.show(snap.state, snap.prompt, self.screen)
        if snap.group == "grasp":
            sphere = self.screen.sphere
            if sphere is not None:
                self.memory["gripped_z"] = sphere[2]
        if self.witness is not None:
            self.witness(self)


class PageClock:
    """The run's clock with the person stepped once before each wait (a tick of the loop):
    ``dualtip.supervisor.rig.Clock``."""

    realtime = False

    def __init__(self, clock: Any, person: PagePerson):
        self._clock, self._person = clock, person
        self.dt = clock.dt

    def now(self) -> float:
        return self._clock.now()

    def wait_until(self, t: float) -> None:
        self._person.step(self.dt)
        self._clock.wait_until(t)


def person_at_page(run: Any, desk: Any, **kwargs: Any) -> PagePerson:
    """Put a ``PagePerson`` at ``run``'s page: the run's clock steps them every tick."""
    person = PagePerson(run, desk, **kwargs)
    run.setup.clock = PageClock(run.setup.clock, person)
    return person


def outcomes(summary: Mapping[str, Any]) -> list[tuple[str, str, float, float]]:
    """(sphere, outcome, error nm, tolerance nm) of each task of a run's summary."""
    return [(t["sphere"], t["outcome"], t["error_nm"], t["tolerance_nm"])
            for t in summary["tasks"]]
