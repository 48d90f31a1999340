"""A task's ``couplings`` and ``detectors`` overrides applied to the leaves they name.

A protocol task may write ``couplings: {GROUP.LEAF.AXIS: NAME}`` to set the coupling a leaf
uses on one axis (replacing the leaf's own on that axis, or adding one), and
``detectors: {GROUP.LEAF: [NAME, …]}`` to add event sources to a leaf (after its own, so a
built-in detector that fires on the same tick wins). The keys are checked by
``dualtip.supervisor.inputs.validate`` and the names against the plugin registry before a run
starts.
"""

from __future__ import annotations

from dataclasses import replace

from dualtip.supervisor.machine.groups import LeafSpec

__all__ = ["with_overrides"]


def with_overrides(spec: LeafSpec, group: str, task) -> LeafSpec:
    """``spec`` with the task's overrides for leaf ``group.spec.name`` (called on entry)."""
    leaf = f"{group}.{spec.name}"
    prefix = f"{leaf}."
    chosen = {key[len(prefix):]: name for key, name in getattr(task, "couplings", {}).items()
              if key.startswith(prefix)}
    added = tuple(getattr(task, "detectors", {}).get(leaf, ()))
    if not chosen and not added:
        return spec
    kept = tuple((axis, name) for axis, name in spec.couplings if axis not in chosen)
    return replace(spec, couplings=kept + tuple(chosen.items()),
                   detectors=spec.detectors + added)
