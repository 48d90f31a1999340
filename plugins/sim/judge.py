"""The evaluator's verdict on one task, from the simulator's truth (summary and benchmarks only).

A task's target is judged where it should be given where the other spheres really are: an
absolute target is its ``(x, y)``; a relative one is resolved (``targets.resolve``) from the
true centres and radii at the end of the run (a push's along the line the sphere truly lay
on when Tip I aligned on it). ``error_nm`` is the x–y distance from the
sphere's true centre to it; beyond the task's tolerance a placed or pushed sphere is
``misplaced``. For a target in a pocket, ``pocket_nm`` is the 3-D distance from the true
centre to the exact pocket of the three true spheres beneath.
"""

from __future__ import annotations

import math

from dualtip.supervisor.estimation.targets import TargetError, references, resolve
from dualtip.supervisor.inputs.protocol import Pocket

__all__ = ["judged"]


def judged(context, spheres, start=None) -> dict:
    """Truth-side fields of ``context``'s task; ``spheres`` the world's spheres (``.id``,
    ``.centre``, ``.radius``) at the end of the run, ``start`` the true (x, y) (m) of a
    pushed sphere when Tip I aligned on it."""
    task = context.task
    truth = {s.id: (tuple(s.centre), s.radius) for s in spheres}
    final = truth[task.sphere][0]
    if task.kind == "push" and start is not None:
        truth[task.sphere] = ((start[0], start[1], final[2]), truth[task.sphere][1])
    verdict: dict = {}
    if references(task.target):
        try:
            target = resolve(task, truth)
        except TargetError as error:
            return {"error_nm": None, "true_target_m": None, "outcome": "misplaced",
                    "judged": f"no true target: {error}"}
        verdict["true_target_m"] = list(target)
        if isinstance(task.target, Pocket):
            verdict["pocket_nm"] = math.dist(final, target) * 1e9
    else:
        target = task.target
    error = math.hypot(final[0] - target[0], final[1] - target[1])
    verdict["error_nm"] = error * 1e9
    if context.outcome in ("placed", "pushed") and error > context.tolerance:
        verdict["outcome"] = "misplaced"
    return verdict
