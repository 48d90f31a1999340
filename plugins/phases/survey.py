"""The survey of a pocket's spheres (method §8), between coarse positioning and the
alignments of a task that places its sphere onto three others (``place_on: spheres``, a
``pocket`` target; ``dualtip.supervisor.machine.groups.task_groups``).

One leaf: Tip I, on the motorized stage, is lowered onto each support's top and read there
(automation ``survey``, ``dualtip.plugins.automations.survey``); the operator waits. The
scene estimate takes each top as the sphere's diameter, and the pocket the task places into
is resolved from it once the sphere is gripped (``measurements.resolve_again``).
"""

from __future__ import annotations

from dualtip.supervisor.machine.groups import NEXT, GroupSpec, LeafSpec

__all__ = ["SURVEY"]

SURVEY = GroupSpec(
    name="survey",
    leaves=(
        LeafSpec("tops", "Tip I is measuring the tops of the spheres under {target}",
                 actuator="motorized", photodiode="I", tip="I", automation="survey"),
    ),
    transitions=(("surveyed", "tops", NEXT),),
)
