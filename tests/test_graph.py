"""``dualtip graph``: every state and every transition of the machine, in Mermaid and DOT."""

from pathlib import Path

import pytest
import yaml
from dualtip.supervisor.cli.main import main
from dualtip.supervisor.inputs.protocol import load_protocol
from dualtip.supervisor.machine.graph import render, state_tree
from dualtip.supervisor.machine.groups import NEXT, TASK_GROUPS
from dualtip.supervisor.registry import build_registry

ROOT = Path(__file__).resolve().parents[1]
PICK_PLACE = ROOT / "protocols" / "pick_place.yaml"
GROUPS = build_registry().table("phase_groups")


@pytest.fixture
def two_tasks(tmp_path) -> Path:
    data = yaml.safe_load(PICK_PLACE.read_text())
    data.update(rig=str(ROOT / "config" / "rig.yaml"), sim=str(ROOT / "config" / "sim.yaml"))
    data["scene"]["spheres"].append({"id": "s2", "position": ["-10 um", "0 um"],
                                     "radius": "2.5 um"})
    data["tasks"].append({"kind": "push", "sphere": "s2", "target": ["-5 um", "0 um"]})
    path = tmp_path / "two.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def handover(kind: str) -> tuple[str, str]:
    """(leaf path within the task, event) by which a task of ``kind`` hands over."""
    last = GROUPS[TASK_GROUPS[kind][-1]]
    event, source, _ = next(t for t in last.transitions if t[2] == NEXT)
    return f"{last.name}.{source}", event


def leaves(nodes):
    for node in nodes:
        yield from leaves(node.children) if node.children else (node,)


@pytest.mark.parametrize("protocol", ["one", "two"])
def test_mermaid_has_every_state_and_transition(protocol, two_tasks):
    path = PICK_PLACE if protocol == "one" else two_tasks
    tasks = load_protocol(path).protocol.tasks
    text = render("p", tasks, "mermaid", GROUPS)
    roots, edges = state_tree(tasks, GROUPS)
    assert text.splitlines()[3] == "stateDiagram-v2"
    for leaf in leaves(roots):
        assert f'state "{leaf.label}" as {leaf.path.replace(".", "_")}' in text
    for event, source, dest in edges:
        assert f"{source.replace('.', '_')} --> {dest.replace('.', '_')} : {event}" in text
    assert "    [*] --> task1\n" in text and "    done --> [*]" in text


def test_mermaid_names_the_composite_a_task_hands_over_to(two_tasks):
    text = render("p", load_protocol(two_tasks).protocol.tasks, "mermaid", GROUPS)
    (leaf1, event1), (leaf2, event2) = handover("pick_place"), handover("push")
    assert f"task1_{leaf1.replace('.', '_')} --> task2 : {event1}" in text
    assert f"task2_{leaf2.replace('.', '_')} --> done : {event2}" in text
    assert "task2 --> fault : fault" in text and "task2 --> failed : abort" in text


def test_dot_clusters_nest_and_edges_into_composites_name_the_cluster(two_tasks):
    text = render("p", load_protocol(two_tasks).protocol.tasks, "dot", GROUPS)
    assert text.startswith('digraph "p" {') and text.endswith("}")
    assert text.count("{") == text.count("}")
    assert 'subgraph "cluster_task2.coarseI" {' in text
    leaf, event = handover("pick_place")
    assert (f'"task1.{leaf}" -> "task2.coarseI.place" '
            f'[label="{event}" lhead="cluster_task2"];') in text
    assert '"task1.coarse.place" -> "failed" [label="abort" ltail="cluster_task1"];' in text
    _, edges = state_tree(load_protocol(two_tasks).protocol.tasks, GROUPS)
    assert text.count(" -> ") == len(edges) + 1  # and the initial arrow


@pytest.mark.parametrize("fmt", ["mermaid", "dot"])
def test_graph_command_prints_the_diagram(capsys, fmt):
    assert main(["graph", str(PICK_PLACE), "--format", fmt]) == 0
    out = capsys.readouterr().out
    assert ("stateDiagram-v2" if fmt == "mermaid" else "digraph") in out
    assert "retractII" in out


def test_graph_of_an_invalid_protocol_exits_2(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text("name: x\nscene: {spheres: []}\ntasks: []\n")
    assert main(["graph", str(path)]) == 2
    assert f"{path}:2: scene.spheres:" in capsys.readouterr().err
