"""Coarse positioning and the automatic substrate detection (SPEC §2 step 1)."""

from __future__ import annotations

from . import NEXT, GroupSpec, LeafSpec, group

COARSE = group(
    GroupSpec(
        name="coarse",
        leaves=(
            LeafSpec("place", "bring both tips beside sphere {sphere} under the microscope, "
                     "then confirm"),
            LeafSpec("lowerI", "detecting the substrate under Tip I", actuator="motorized",
                     photodiode="I", tip="I", automation="lower", detectors=("surface",)),
            LeafSpec("retractI", "retracting Tip I to h0", actuator="motorized", photodiode="I",
                     tip="I", automation="retract"),
            LeafSpec("lowerII", "detecting the substrate under Tip II", actuator="piezotube",
                     photodiode="II", tip="II", automation="lower", detectors=("surface",)),
            LeafSpec("retractII", "retracting Tip II to h0", actuator="piezotube",
                     photodiode="II", tip="II", automation="retract"),
        ),
        transitions=(
            ("confirm", "place", "lowerI"),
            ("surface", "lowerI", "retractI"),
            ("settled", "retractI", "lowerII"),
            ("surface", "lowerII", "retractII"),
            ("settled", "retractII", NEXT),
        ),
    )
)
