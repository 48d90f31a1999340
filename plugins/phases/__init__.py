"""Built-in phase groups: the leaf states each protocol task expands to (SPEC §2).

A task kind is a sequence of group names (``dualtip.supervisor.machine.groups.TASK_GROUPS``);
a plugin may provide a group of its own or, with the built-in one disabled, replace one.
"""

from __future__ import annotations

from dualtip.supervisor.hookspecs import hookimpl

__all__ = ["dualtip_phase_groups"]


@hookimpl
def dualtip_phase_groups():
    from .align import ALIGN_I, ALIGN_II
    from .coarse import COARSE, COARSE_I
    from .pickplace import GRASP, PICKPLACE, RELEASE
    from .push import PUSH
    from .survey import SURVEY

    return {group.name: group for group in (COARSE, COARSE_I, SURVEY, ALIGN_I, ALIGN_II,
                                            GRASP, PICKPLACE, RELEASE, PUSH)}
