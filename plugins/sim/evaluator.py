"""The evaluator of a simulated run: the ground truth, for whoever scores the run.

``make_setup`` returns it beside the ``Setup``
(``dualtip.supervisor.hookspecs.dualtip_rig_adapters``); ``dualtip run``'s summary, the
benchmarks and the tests read it; the loop, the supervisor and the simulated operator never
see it (SPEC §7; tests/test_fence.py proves it). Nothing in a run calls it: the summary
reads it at the end, a benchmark's tick observer between ticks.
"""

from __future__ import annotations

from dualtip.plugins.sim.judge import judged
from dualtip.plugins.sim.world import TIPS, World

__all__ = ["SimEvaluator"]


class SimEvaluator:
    """The truth of one simulated run; ``world`` is the simulated world itself."""

    def __init__(self, world: World):
        self.world = world

    def sphere(self, sphere_id: str) -> tuple[tuple[float, float, float], float]:
        """A sphere's true centre (sample frame, m) and radius (m)."""
        sphere = self.world.sphere(sphere_id)
        x, y, z = sphere.centre
        return (x, y, z), sphere.radius

    def tip(self, name: str) -> tuple[float, float, float]:
        """The true apex of Tip I or II in the sample frame, m."""
        return self.world.tip_in_sample(name)

    @property
    def amplitude_noise(self) -> float:
        """rms amplitude noise per sample, m."""
        return self.world.sim.tapping.noise

    def report(self, context) -> dict:
        """Truth for the run summary: where the task's sphere ended up (sample frame) and
        the verdict on it (``judge.judged``: error to the true target, misplaced, pocket);
        ``alignment`` the y distance of each tip from the sphere's centre when the operator
        confirmed its contact (``World.witness``).
        """
        (x, y, z), radius = self.sphere(context.task.sphere)
        report = {
            "final_m": [x, y, z],
            "radius_m": radius,
            **judged(context, self.world.spheres, self.world.lines.get(context.index)),
        }
        alignment = {}
        for tip in TIPS:
            fit = context.fits.get(tip)
            error = self.world.alignment.get((context.index, tip))
            if fit is not None or error is not None:
                alignment[tip] = {
                    "error_nm": None if error is None else error * 1e9,
                    "estimator": None if fit is None else fit.estimator,
                }
        if alignment:
            report["alignment"] = alignment
        return report
