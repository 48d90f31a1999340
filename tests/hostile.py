"""Hypothesis strategies for hostile inputs: the shipped protocols and configurations
mutated structurally (types swapped, keys dropped, duplicated or misspelt, numbers made
nan, inf, huge or negative, unit strings mangled, aliases, deep nesting, invalid UTF-8,
binary files), and plugin modules that do everything wrong a plugin can do at load time.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import yaml
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]


def _shipped(name: str) -> dict:
    document = yaml.safe_load((ROOT / "protocols" / name).read_text(encoding="utf-8"))
    document["rig"] = str(ROOT / "config" / "rig.yaml")
    document["sim"] = str(ROOT / "config" / "sim.yaml")
    return document


PROTOCOLS = {"pick_place": _shipped("pick_place.yaml"), "pyramid": _shipped("pyramid.yaml")}
CONFIGS = {name: yaml.safe_load((ROOT / "config" / f"{name}.yaml").read_text(encoding="utf-8"))
           for name in ("rig", "sim")}

NUMBERS = [math.nan, math.inf, -math.inf, 1e300, -1e300, 10**400, -(10**400), 2**64, -1, 0,
           -2.5e-6, 1e-300, 2.5, 1e6]
UNIT_MANGLES = [
    lambda t: "1/0 um", lambda t: "9**9**9 um", lambda t: f"({t}", lambda t: f"{t})",
    lambda t: t.replace(" ", ""), lambda t: t.replace(" ", "  *  "), lambda t: f"{t} {t}",
    lambda t: t.split(" ")[0], lambda t: f"{t.split(' ')[0]} kg", lambda t: f"nan {t}",
    lambda t: f"{t.split(' ')[0]} " + "m*" * 9 + "m", lambda t: "1" + "0" * 400 + " um",
    lambda t: t.replace("u", "µ"), lambda t: t + "^99", lambda t: t.replace("e", "e9999"),
    lambda t: "-" + t, lambda t: "", lambda t: "2 + 3 um", lambda t: "__import__('os')",
]
scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-(10**20), 10**20),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8),
    st.sampled_from(NUMBERS), st.sampled_from(["1 um", "3 N", "pick_place", "s1", "-5 mm"]),
)
documents = st.recursive(
    scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=4),
                            st.dictionaries(st.one_of(st.text(max_size=6), st.integers()),
                                            inner, max_size=4)),
    max_leaves=12,
)


def paths(node, prefix=()):
    """Every key path of a nested document."""
    yield prefix
    if isinstance(node, dict):
        for key, value in node.items():
            yield from paths(value, (*prefix, key))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield from paths(value, (*prefix, index))


def _at(document, path):
    node = document
    for part in path:
        node = node[part]
    return node


def _nested(depth: int, as_mapping: bool):
    node: object = 1
    for _ in range(depth):
        node = {"k": node} if as_mapping else [node]
    return node


def _misspelt(draw, key: str) -> str:
    if not key:
        return "x"
    index = draw(st.integers(0, len(key) - 1))
    how = draw(st.sampled_from(["drop", "double", "swap", "case"]))
    if how == "drop":
        return key[:index] + key[index + 1:] or "x"
    if how == "double":
        return key[:index] + key[index] + key[index:]
    if how == "swap":
        return key[:index] + draw(st.sampled_from("aeiouxz_")) + key[index + 1:]
    return key.upper()


def _mutate(draw, document) -> object:
    """One structural change at a random place of ``document`` (changed in place, or
    returned when the whole document is replaced)."""
    path = draw(st.sampled_from(list(paths(document))))
    action = draw(st.sampled_from(["swap", "drop", "misspell", "number", "unit", "deep",
                                   "copy", "grow"]))
    if not path:
        return draw(documents) if action == "swap" else document
    parent, key = _at(document, path[:-1]), path[-1]
    value = parent[key]
    if action == "swap":
        parent[key] = draw(documents)
    elif action == "drop":
        del parent[key]
    elif action == "misspell" and isinstance(key, str):
        parent[_misspelt(draw, key)] = parent.pop(key)
    elif action == "number":
        parent[key] = draw(st.sampled_from(NUMBERS))
    elif action == "unit" and isinstance(value, str):
        parent[key] = draw(st.sampled_from(UNIT_MANGLES))(value)
    elif action == "deep":
        parent[key] = _nested(draw(st.integers(1, 80)), draw(st.booleans()))
    elif action == "copy" and isinstance(parent, list):
        parent.insert(key, copy.deepcopy(value))
    elif action == "grow" and isinstance(value, list) and value:
        value.extend(copy.deepcopy(value[-1]) for _ in range(draw(st.integers(1, 60))))
    return document


def _laughs(levels: int) -> str:
    lines = ["lol0: &lol0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    lines += [f"lol{n}: &lol{n} [{', '.join([f'*lol{n - 1}'] * 9)}]" for n in range(1, levels)]
    return "\n".join(lines) + "\n"


def _insert(draw, data: bytes, piece: bytes) -> bytes:
    at = draw(st.integers(0, len(data)))
    return data[:at] + piece + data[at:]


def _text_mutation(draw, text: str) -> str | bytes:
    """One change to the YAML text itself: what a document cannot express."""
    lines = text.splitlines(keepends=True)
    action = draw(st.sampled_from(["duplicate-line", "self-alias", "laughs", "anchor",
                                   "utf8", "binary", "control", "truncate", "tab", "bom"]))
    data = text.encode("utf-8")
    if action == "duplicate-line" and lines:
        index = draw(st.integers(0, len(lines) - 1))
        return "".join([*lines[:index + 1], lines[index], *lines[index + 1:]])
    if action == "self-alias":
        return text + "loop: &loop [1, *loop]\n"
    if action == "laughs":
        return _laughs(draw(st.integers(1, 9))) + text
    if action == "anchor":
        return text.replace("scene:", "scene: &scene", 1) + "again: *scene\n"
    if action == "utf8":
        return _insert(draw, data, draw(st.sampled_from([b"\xff", b"\xc3\x28", b"\xed\xa0\x80",
                                                         b"\xf0\x28\x8c\x28", b"\x80"])))
    if action == "binary":
        return draw(st.binary(min_size=1, max_size=300))
    if action == "control":
        return _insert(draw, data, draw(st.sampled_from([b"\x00", b"\x01", b"\x1b", b"\x7f"])))
    if action == "truncate":
        return text[:draw(st.integers(0, len(text)))]
    if action == "tab" and lines:
        index = draw(st.integers(0, len(lines) - 1))
        lines[index] = "\t" + lines[index]
        return "".join(lines)
    return "\ufeff" + text


@st.composite
def hostile_yaml(draw, shipped: dict) -> str | bytes:
    """One of the ``shipped`` documents, mutated structurally, as YAML text or bytes."""
    document = copy.deepcopy(shipped[draw(st.sampled_from(sorted(shipped)))])
    for _ in range(draw(st.integers(1, 4))):
        document = _mutate(draw, document)
    text = yaml.safe_dump(document, sort_keys=False, allow_unicode=True)
    if draw(st.integers(0, 3)) == 0:
        return _text_mutation(draw, text)
    return text


RETURNS = ["{}", "None", "[1, 2]", "42", "'law'", "{'law': Law}", "{'law': 5}", "{3: Law}",
           "{'': Law}", "{'null': Law}", "{'law': lambda: None}", "{'law': Law()}",
           "{'law': Law, 'other': print}"]
FORCES = ["0.0", "-1.0", "float('nan')", "float('inf')", "1j", "[0.0]", "None", "'x'", "True",
          "10 ** 400", "signals.force_I", "signals.nope", "1 / 0"]
HOOKS = ["dualtip_couplings", "dualtip_coupling", "dualtip_couplingz", "dualtip_detectors",
         "dualtip_estimators", "dualtip_automations", "dualtip_rig_adapters",
         "dualtip_phase_groups", "dualtip_state_entered", "dualtip_run_finished"]
IMPORT_TIME = ["", "", "", "raise ValueError('no')", "raise SystemExit(3)", "1 / 0",
               "import no_such_module_of_ours", "raise KeyError", "x = undefined_name"]


@st.composite
def hostile_plugins(draw) -> str:
    """The source of a plugin module: a coupling class and one hook, each maybe wrong."""
    signature = draw(st.sampled_from(["self, params, axis", "self, params", "self, *args",
                                      "self", "self, params, axis, extra"]))
    init = draw(st.sampled_from(["pass", "raise RuntimeError('init')", "self.axis = axis"]))
    reset = draw(st.sampled_from(["    def reset(self):\n        pass\n",
                                  "    def reset(self):\n        raise OSError('reset')\n",
                                  "    reset = 5\n", ""]))
    representation = draw(st.sampled_from(["", "    def __repr__(self):\n        return 5\n"]))
    hook = draw(st.sampled_from(HOOKS))
    arguments = "state, event, t" if hook == "dualtip_state_entered" else (
        "summary" if hook == "dualtip_run_finished" else "")
    body = (f"raise {draw(st.sampled_from(['ValueError', 'SystemExit', 'MemoryError']))}()"
            if draw(st.integers(0, 5)) == 0 else f"return {draw(st.sampled_from(RETURNS))}")
    marker = "@hookimpl\n" if draw(st.integers(0, 4)) else ""
    return (f"from dualtip.supervisor.hookspecs import hookimpl\n"
            f"{draw(st.sampled_from(IMPORT_TIME))}\n\n"
            f"class Law:\n    def __init__({signature}):\n        {init}\n"
            f"    def __call__(self, signals, dt):\n"
            f"        return {draw(st.sampled_from(FORCES))}\n{reset}{representation}\n"
            f"{marker}def {hook}({arguments}):\n    {body}\n")
