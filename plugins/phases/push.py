"""Pushing a sphere along the substrate with Tip I (issue 5 item 2; SPEC §5 sphere 3).

After ``coarseI`` and ``alignI`` Tip I is in full contact on the sphere's −x side, on its
grasp line. In ``push`` the handle drives the nanostage in x–y (the sample moves under the
fixed tip: pushing the sphere towards +x moves the tip +x relative to the sample), the
feedback is the amplitude repulsion on x (``push_x``) and the grasp-line spring on y, which
keeps the tip on the push line. The ``pushed`` detector follows the sphere's centre from
the amplitude and fires once it has travelled the task's displacement: the handle is no
longer followed, and ``back`` withdraws Tip I along −x, leaving the sphere at its target.
Towards a target relative to other spheres, once the followed centre is within
``push.seek`` of the target's σ of it, the detector fires ``seek``: ``seek`` is the same
push (the same couplings, the same detector carried over on the task's context) with the
screen asking the operator to push slowly, so that the touch's small amplitude step is
felt over less slide.
"""

from __future__ import annotations

from dualtip.supervisor.machine.groups import NEXT, GroupSpec, LeafSpec

__all__ = ["PUSH"]

PUSH = GroupSpec(
    name="push",
    leaves=(
        LeafSpec("push", "push sphere {sphere} towards +x to {target}",
                 actuator="nanostage", axes="xy", photodiode="I", tip="I",
                 couplings=(("x", "push_x"), ("y", "grasp_line_y")),
                 detectors=("pushed",)),
        LeafSpec("seek", "seeking the touch of sphere {sphere}: push slowly",
                 actuator="nanostage", axes="xy", photodiode="I", tip="I",
                 couplings=(("x", "push_x"), ("y", "grasp_line_y")),
                 detectors=("pushed",)),
        LeafSpec("back", "pushed: Tip I backs off along −x", actuator="nanostage",
                 photodiode="I", tip="I", automation="back_off"),
    ),
    transitions=(
        ("seek", "push", "seek"),
        ("pushed", "push", "back"),
        ("pushed", "seek", "back"),
        ("backed", "back", NEXT),
    ),
)
