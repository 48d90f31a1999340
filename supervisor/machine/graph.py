"""The protocol's state machine as a diagram: Mermaid ``stateDiagram-v2`` or Graphviz DOT.

Drawn from ``dualtip.supervisor.machine.hierarchy.build_states`` (the same data the machine is
built from), so it needs no rig. Tasks and groups become nested clusters, leaves their states; every
transition is an arrow labelled with its event. The ``fault`` transition, allowed from
anywhere, is drawn once per task.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

from dualtip.supervisor.machine.hierarchy import build_states

__all__ = ["FORMATS", "StateNode", "render", "state_tree"]


@dataclass(slots=True)
class StateNode:
    """A state of the machine: full dotted ``path``, its children and initial child."""

    path: str
    label: str
    children: list[StateNode] = field(default_factory=list)
    initial: str | None = None


def _node(spec, parent: str) -> StateNode:
    if isinstance(spec, str):
        spec = {"name": spec}
    path = f"{parent}.{spec['name']}" if parent else spec["name"]
    children = [_node(child, path) for child in spec.get("children", ())]
    return StateNode(path, spec["name"], children, spec.get("initial"))


def state_tree(tasks, groups) -> tuple[list[StateNode], list[tuple[str, str, str]]]:
    """Top-level states and ``(event, source, dest)`` transitions.

    ``*`` and lists of sources are expanded; a conditional return from a hold (``resume``,
    ``reset``: back to the interrupted leaf) is drawn once, to that leaf's task.
    """
    states, transitions = build_states(tasks, groups)
    roots = [_node(spec, "") for spec in states]
    tasks_ = [root.path for root in roots if root.children]
    edges: dict[tuple[str, str, str], None] = {}
    for t in transitions:
        source = t["source"]
        sources = tasks_ if source == "*" else source if isinstance(source, list) else [source]
        dest = t["dest"].split(".", 1)[0] if t.get("conditions") else t["dest"]
        edges.update(((t["trigger"], s, dest), None) for s in sources)
    return roots, list(edges)


def _index(roots: list[StateNode]) -> dict[str, StateNode]:
    table: dict[str, StateNode] = {}
    stack = list(roots)
    while stack:
        node = stack.pop()
        table[node.path] = node
        stack.extend(node.children)
    return table


def _initial_leaf(node: StateNode, table: dict[str, StateNode]) -> str:
    while node.children:
        node = table[f"{node.path}.{node.initial}"]
    return node.path


def _mermaid_id(path: str) -> str:
    return path.replace(".", "_")


def _mermaid_state(node: StateNode, depth: int, out: list[str]) -> None:
    pad = "    " * depth
    ident = _mermaid_id(node.path)
    out.append(f'{pad}state "{node.label}" as {ident}')
    if node.children:
        out.append(f"{pad}state {ident} {{")
        out.append(f"{pad}    [*] --> {_mermaid_id(f'{node.path}.{node.initial}')}")
        for child in node.children:
            _mermaid_state(child, depth + 1, out)
        out.append(f"{pad}}}")


def mermaid(title: str, roots: list[StateNode], edges) -> str:
    out = ["---", f"title: {json.dumps(title)}", "---", "stateDiagram-v2"]
    for root in roots:
        _mermaid_state(root, 1, out)
    out.append(f"    [*] --> {_mermaid_id(roots[0].path)}")
    for event, source, dest in edges:
        out.append(f"    {_mermaid_id(source)} --> {_mermaid_id(dest)} : {event}")
    out.extend(f"    {root.path} --> [*]" for root in roots if not root.children)
    return "\n".join(out)


def _dot_state(node: StateNode, depth: int, out: list[str]) -> None:
    pad = "  " * depth
    if node.children:
        out.append(f'{pad}subgraph "cluster_{node.path}" {{')
        out.append(f'{pad}  label="{node.label}";')
        for child in node.children:
            _dot_state(child, depth + 1, out)
        out.append(f"{pad}}}")
    else:
        shape = ' shape=doublecircle' if depth == 1 else ""
        out.append(f'{pad}"{node.path}" [label="{node.label}"{shape}];')


def dot(title: str, roots: list[StateNode], edges) -> str:
    table = _index(roots)
    out = [f"digraph {json.dumps(title)} {{", "  compound=true;",
           '  node [shape=box style=rounded];', '  "[*]" [shape=point];']
    for root in roots:
        _dot_state(root, 1, out)
    out.append(f'  "[*]" -> "{_initial_leaf(roots[0], table)}";')
    for event, source, dest in edges:
        tail, head = table[source], table[dest]
        attributes = [f'label="{event}"']
        if tail.children:
            attributes.append(f'ltail="cluster_{source}"')
        if head.children:
            attributes.append(f'lhead="cluster_{dest}"')
        out.append(f'  "{_initial_leaf(tail, table)}" -> "{_initial_leaf(head, table)}" '
                   f'[{" ".join(attributes)}];')
    out.append("}")
    return "\n".join(out)


FORMATS = {"mermaid": mermaid, "dot": dot}


def render(title: str, tasks, fmt: str, groups) -> str:
    """The machine of ``tasks`` (phase ``groups`` by name) in ``fmt`` (``mermaid``, ``dot``)."""
    roots, edges = state_tree(tasks, groups)
    return FORMATS[fmt](title, roots, edges)
