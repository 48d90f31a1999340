"""Tip alignment, Tip I then Tip II (SPEC §2 steps 2–3): explore → guided → contact.

On entry each leaf switches S1 (Tip I: the nanostage moves the sample under it; Tip II: the
piezotube moves the tip) and S2 (the tip's photodiode), maps the handle's x–y onto the
actuator (z held at h0) and activates Eq. 3 on x, plus Eq. 4 on y once the guide exists.
The ``guide`` detector fires ``guided`` when the fit of the contact points is accepted,
``full_contact`` fires ``contact`` when the amplitude reaches ``A_CP``; the operator
confirms full contact.
"""

from __future__ import annotations

from dualtip.supervisor.machine.groups import NEXT, GroupSpec, LeafSpec

__all__ = ["ALIGN_I", "ALIGN_II"]

X_ONLY = (("x", "amplitude_x"),)
X_AND_GUIDE = (("x", "amplitude_x"), ("y", "grasp_line_y"))


def _align(name: str, tip: str, actuator: str) -> GroupSpec:
    switches = {"actuator": actuator, "axes": "xy", "photodiode": tip, "tip": tip}
    return GroupSpec(
        name=name,
        leaves=(
            LeafSpec("explore", f"Tip {tip}: explore the facing side of sphere {{sphere}}",
                     couplings=X_ONLY, detectors=("guide",), **switches),
            LeafSpec("guided", f"Tip {tip}: guide found; follow it to the grasp line and "
                     "approach", couplings=X_AND_GUIDE, detectors=("full_contact",),
                     **switches),
            LeafSpec("contact", f"Tip {tip}: press to full contact, then confirm",
                     couplings=X_AND_GUIDE, **switches),
        ),
        transitions=(
            ("guided", "explore", "guided"),
            ("contact", "guided", "contact"),
            ("confirm", "contact", NEXT),
        ),
    )


ALIGN_I = _align("alignI", "I", "nanostage")
ALIGN_II = _align("alignII", "II", "piezotube")
