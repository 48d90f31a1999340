"""Grasp, pick-and-place (Table III sub-states) and release (SPEC §2 steps 4–6).

During pick-and-place the handle drives the nanostage in x, y, z (switch S1) and the
feedback comes from the sum of both photodiodes (switch S2, ``F_ao``, Eq. 8) through the
task's scheme, ``feel_z`` (Eq. 9) or ``assist_z`` (Eq. 10). The leaves are the steps of
Table III; ``A`` has no feedback yet (``F0`` just acquired: on the substrate the
assistive law has a negative stiffness, so it only starts once the lift is under way),
``F`` stops following the handle and holds the nanostage where the force came back to
``F0`` (the automatic vertical stop, automation ``vertical_stop``) and has no feedback.
``AB`` fails the task at once (``lift_limit``) when the nanostage reaches the end of its
travel, or stops following, before any pull-off: it never waits there for the timeout.
A sphere that slips out of the grip in any sub-state — lifted, carried, placed or waiting
for release — raises ``lost`` (its detector runs before ``placed``: both forces at zero
would otherwise read as "back at F0"); from there the operator's ``again`` goes back to
coarse positioning (the tips are wherever the lift left them: the substrate is detected
again under each) and the alignments, and the sphere is picked again.
"""

from __future__ import annotations

from dualtip.supervisor.machine.groups import NEXT, GroupSpec, LeafSpec

FEEDBACK = (("z", "{feedback}_z"),)
LOST = ("lost",)


def _carry(name: str, prompt: str, *detectors: str, couplings=FEEDBACK) -> LeafSpec:
    return LeafSpec(name, prompt, actuator="nanostage", axes="xyz", photodiode="sum",
                    couplings=couplings, detectors=detectors)


GRASP = GroupSpec(
    name="grasp",
    leaves=(
        LeafSpec("squeeze", "push Tip II onto sphere {sphere} and set the grip, then confirm",
                 actuator="piezotube", axes="x", photodiode="sum", tip="II"),
        LeafSpec("record", "recording the grip forces F_I0, F_II0", actuator="nanostage",
                 photodiode="sum", automation="record_grip"),
    ),
    transitions=(
        ("confirm", "squeeze", "record"),
        ("recorded", "record", NEXT),
    ),
)

PICKPLACE = GroupSpec(
    name="pickplace",
    leaves=(
        _carry("A", "lift sphere {sphere} off the substrate", "lift", *LOST,
               couplings=(("z", "null"),)),
        _carry("AB", "pulling against adhesion", "pulloff", *LOST, "lift_limit"),
        _carry("BC", "pull-off", "detached", *LOST),
        _carry("CD", "detached: carry the sphere towards {target}", "transport", *LOST),
        _carry("D", "transport to {target}", "placing", *LOST),
        _carry("DE", "placing", *LOST, "back", "placed"),
        _carry("E", "back at the pull-off height", *LOST, "descend", "placed"),
        _carry("EF", "lower onto the substrate", *LOST, "placed"),
        LeafSpec("F", "placed: vertical motion stopped; confirm to release",
                 actuator="nanostage", photodiode="sum", automation="vertical_stop",
                 detectors=LOST),
        LeafSpec("lost", "sphere {sphere} lost: confirm 'again' to re-align and pick it",
                 actuator="nanostage", photodiode="sum", couplings=FEEDBACK),
    ),
    transitions=(
        ("lift", "A", "AB"),
        ("pulloff", "AB", "BC"),
        ("detached", "BC", "CD"),
        ("transport", "CD", "D"),
        ("placing", "D", "DE"),
        ("back", "DE", "E"),
        ("placed", "DE", "F"),
        ("descend", "E", "EF"),
        ("placed", "E", "F"),
        ("placed", "EF", "F"),
        ("confirm", "F", NEXT),
        *(("lost", leaf, "lost") for leaf in ("A", "AB", "BC", "CD", "D", "DE", "E", "EF", "F")),
        ("again", "lost", "coarse"),
    ),
)

RELEASE = GroupSpec(
    name="release",
    leaves=(
        LeafSpec("apartII", "moving Tip II away along y", actuator="piezotube",
                 photodiode="sum", tip="II", automation="part"),
        LeafSpec("apartI", "moving Tip I away along y", actuator="motorized",
                 photodiode="sum", tip="I", automation="part"),
    ),
    transitions=(
        ("parted", "apartII", "apartI"),
        ("parted", "apartI", NEXT),
    ),
)
