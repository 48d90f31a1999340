"""The protocol's phases as data: leaf states, their switches and couplings, their events.

Each group (coarse, alignI, …) is a list of leaf specs and the events that move between
them; a task kind is a sequence of groups. ``dualtip.supervisor.machine.hierarchy`` turns this
into a ``HierarchicalMachine``; the loop never branches on phase names. The groups
themselves are plugins (hook ``dualtip_phase_groups``; the built-ins are in
``dualtip.plugins.phases``).
"""

from __future__ import annotations

from dataclasses import dataclass

from dualtip.supervisor.inputs.protocol import Pocket

__all__ = ["NEXT", "TASK_GROUPS", "GroupSpec", "LeafSpec", "task_groups"]

NEXT = "^next"
"""Destination meaning: the first leaf of the task's next group (or the next task)."""


@dataclass(frozen=True, slots=True)
class LeafSpec:
    """One leaf state.

    ``actuator`` is switch S1 (what the handle or an automation drives), ``axes`` the handle
    axes mapped onto it, ``photodiode`` switch S2 (``I``, ``II`` or ``sum``), ``tip`` the tip
    whose approach direction the couplings use. ``couplings`` pairs an axis with a coupling
    name (``{feedback}`` is replaced by the task's scheme). ``automation`` names a motion the
    supervisor performs itself; ``detectors`` name the event sources active in this leaf.
    """

    name: str
    prompt: str
    actuator: str | None = None
    axes: str = ""
    photodiode: str | None = None
    tip: str | None = None
    couplings: tuple[tuple[str, str], ...] = ()
    automation: str | None = None
    detectors: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True)
class GroupSpec:
    """A composite state: its leaves (the first is initial) and its internal events.

    ``transitions`` are ``(event, source leaf, destination)``; the destination is a leaf of
    this group, ``NEXT``, or a group name of the same task (e.g. ``alignI`` to re-align).
    """

    name: str
    leaves: tuple[LeafSpec, ...]
    transitions: tuple[tuple[str, str, str], ...]

    def leaf(self, name: str) -> LeafSpec:
        return next(leaf for leaf in self.leaves if leaf.name == name)



TASK_GROUPS: dict[str, tuple[str, ...]] = {
    "pick_place": ("coarse", "alignI", "alignII", "grasp", "pickplace", "release"),
    "push": ("coarseI", "alignI", "push"),
}
"""The phase groups each task kind expands to, in order (`task_groups` adds the survey)."""


def task_groups(task) -> tuple[str, ...]:
    """The phase groups ``task`` expands to: its kind's ``TASK_GROUPS``, and for a sphere
    placed into the pocket of others (``place_on: spheres``, a ``pocket`` target) the
    ``survey`` of those spheres' tops right after coarse positioning (method §8)."""
    groups = TASK_GROUPS[task.kind]
    if (getattr(task, "place_on", "substrate") == "spheres"
            and isinstance(getattr(task, "target", None), Pocket)):
        return (groups[0], "survey", *groups[1:])
    return groups
