"""The compiled leaf-to-leaf transitions (``hierarchy.leaf_transitions``) end where the
``HierarchicalMachine`` would, and a run through them notifies what the machine's callbacks
would."""

from pathlib import Path

import pytest
from dualtip.supervisor.machine.hierarchy import (
    HOLDS,
    _Machine,
    build_states,
    leaf_transitions,
)
from dualtip.supervisor.run import RunOptions, prepare

PROTOCOLS = Path(__file__).resolve().parents[1] / "protocols"


class Model:
    state = ""


@pytest.fixture(scope="module", params=["pick_place.yaml", "pyramid.yaml"],
                ids=["pick_place", "pyramid"])
def machine_data(request):
    run = prepare(RunOptions(protocol=PROTOCOLS / request.param, rig="null", max_time=0.01))
    context = run.supervisor.run
    return build_states([t.task for t in context.tasks],
                        context.registry.table("phase_groups"))


def test_each_compiled_transition_ends_where_the_machine_ends(machine_data):
    states, transitions = machine_data
    table = leaf_transitions(states, transitions)
    model = Model()
    machine = _Machine(model=model, states=states, transitions=transitions,
                       initial=states[0]["name"], auto_transitions=False,
                       model_attribute="state")
    assert len(table) > 20
    for (leaf, event), dest in table.items():
        machine.set_state(leaf, model=model)
        assert model.trigger(event), (leaf, event)
        assert model.state == dest, (leaf, event)


def test_holds_parents_and_conditions_are_left_to_the_machine(machine_data):
    states, transitions = machine_data
    table = leaf_transitions(states, transitions)
    leaves = {leaf for leaf, _ in table}
    assert not any(dest in HOLDS for dest in table.values())
    assert not any(event in ("pause", "abort", "fault", "resume", "reset")
                   for _, event in table)
    assert all(leaf.count(".") == 2 for leaf in leaves), "task leaves only"


def test_a_run_through_the_table_records_the_machines_events():
    run = prepare(RunOptions(protocol=PROTOCOLS / "pick_place.yaml", max_time=20.0))
    run.loop.run()
    events = run.events
    assert events[0] == (0.0, "start", "", "task1.coarse.place")
    sources = [source for _, _, source, _ in events[1:]]
    dests = [dest for _, _, _, dest in events]
    assert sources == dests[:-1], "each change leaves the leaf the last one entered"
    assert ("surface", "task1.coarse.lowerII", "task1.coarse.retractII") in [
        (event, source, dest) for _, event, source, dest in events]


def test_each_leafs_spec_is_resolved_when_the_machine_is_built(monkeypatch):
    """A phase entry looks its leaf's spec up: the overrides are applied before the first
    tick, and no entry applies them again."""
    from dualtip.supervisor.machine import hierarchy

    run = prepare(RunOptions(protocol=PROTOCOLS / "pick_place.yaml", max_time=3.6))
    sup = run.supervisor
    leaves = {leaf for leaf, _ in sup._leaf_transitions} | {
        dest for dest in sup._leaf_transitions.values() if dest.startswith("task")}
    assert leaves <= set(sup._specs) and len(sup._specs) >= len(leaves) > 20
    assert sup._specs["task1.coarse.lowerII"].automation == "lower"

    def applied_on_entry(*args):
        raise AssertionError("overrides applied on a tick")

    monkeypatch.setattr(hierarchy, "with_overrides", applied_on_entry)
    run.loop.run()
    entered = [dest for _, _, _, dest in run.events]
    assert entered[:5] == ["task1.coarse.place", "task1.coarse.level", "task1.coarse.lowerII",
                           "task1.coarse.retractII", "task1.coarse.calibrate"]
    assert not sup.faults


def test_a_prompt_shows_the_tasks_target_again_once_it_is_resolved_anew():
    run = prepare(RunOptions(protocol=PROTOCOLS / "pick_place.yaml", rig="null", max_time=0.01))
    sup = run.supervisor
    task = sup.run.task
    task.target = (1e-6, -2e-6, 0.0)
    first = sup._prompt_fields()
    assert first["target"] == "(1.000, -2.000) µm"
    assert sup._prompt_fields() is first, "the same target: the fields formatted once"
    task.target = (1.5e-6, -2e-6, 0.0)  # resolve_again after a grip moves it
    assert sup._prompt_fields()["target"] == "(1.500, -2.000) µm"
    task.target = None
    assert sup._prompt_fields()["target"] == "its target"
