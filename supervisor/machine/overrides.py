"""A task's ``couplings`` overrides applied to the leaves it names.

A protocol task may write ``couplings: {GROUP.LEAF.AXIS: NAME}`` to set the coupling a leaf
uses on one axis (replacing the leaf's own on that axis, or adding one). The keys are checked
by ``dualtip.supervisor.inputs.validate`` and the names against the plugin registry before a run
starts.
"""

from __future__ import annotations

from dataclasses import replace

from dualtip.supervisor.machine.groups import LeafSpec

__all__ = ["with_couplings"]


def with_couplings(spec: LeafSpec, group: str, task) -> LeafSpec:
    """``spec`` with the task's overrides for leaf ``group.spec.name`` (called on entry)."""
    prefix = f"{group}.{spec.name}."
    chosen = {key[len(prefix):]: name for key, name in getattr(task, "couplings", {}).items()
              if key.startswith(prefix)}
    if not chosen:
        return spec
    kept = tuple((axis, name) for axis, name in spec.couplings if axis not in chosen)
    return replace(spec, couplings=kept + tuple(chosen.items()))
