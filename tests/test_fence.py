"""The truth is fenced (DESIGN "Honesty rules", SPEC §7): nothing handed to the supervisor or
the simulated operator holds the simulated world, no module of either names it, and a run
does not depend on its evaluator."""

from __future__ import annotations

import ast
import dataclasses
import functools
import io
import types
from collections import deque
from pathlib import Path

import numpy as np
import pytest
from dualtip.plugins.sim.calibration import TrueConstants
from dualtip.plugins.sim.evaluator import SimEvaluator
from dualtip.plugins.sim.grip import Grip
from dualtip.plugins.sim.microscope import Microscope
from dualtip.plugins.sim.rig import Controls
from dualtip.plugins.sim.stages import ClosedLoopStage, ManualStage, Piezotube
from dualtip.plugins.sim.world import Sphere, World
from dualtip.supervisor.cli.stepper import Stepper, SteppingClock
from dualtip.supervisor.records.run_recorder import RunRecorder
from dualtip.supervisor.rig import Setup
from dualtip.supervisor.run import RunOptions, prepare, summarise

ROOT = Path(__file__).resolve().parents[1]
PYRAMID = ROOT / "protocols" / "pyramid.yaml"
PICK_PLACE = ROOT / "protocols" / "pick_place.yaml"
FENCED = (ROOT / "supervisor", ROOT / "plugins" / "sim" / "operator")
TRUTH_MODULES = ("world", "evaluator")
TRUTH = (World, SimEvaluator, Sphere, TrueConstants, Grip, ClosedLoopStage, ManualStage,
         Piezotube)
"""What holds true positions, constants or the world."""
TRUTH_FIELDS = {"final_m", "radius_m", "error_nm", "alignment"}
"""Fields every scored task has from the evaluator; `OPTIONAL_TRUTH` those some have."""
OPTIONAL_TRUTH = {"true_target_m", "pocket_nm", "judged"}


# -- static: no fenced module names the world ---------------------------------------------


def _fenced_modules() -> list[Path]:
    return sorted(path for folder in FENCED for path in folder.rglob("*.py"))


def _violations(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if module.rpartition(".")[2] in TRUTH_MODULES and (
                    node.level or module.startswith(("dualtip.plugins.sim", "plugins.sim"))):
                found.append(f"line {node.lineno}: imports {module}")
            found += [f"line {node.lineno}: imports {alias.name}" for alias in node.names
                      if alias.name in ("World", *TRUTH_MODULES)]
        elif isinstance(node, ast.Import):
            found += [f"line {node.lineno}: imports {alias.name}" for alias in node.names
                      if alias.name.rpartition(".")[2] in TRUTH_MODULES]
        elif isinstance(node, ast.Name) and node.id == "World":
            found.append(f"line {node.lineno}: names World")
        elif isinstance(node, ast.Attribute) and node.attr in ("World", "_world"):
            found.append(f"line {node.lineno}: reaches .{node.attr}")
        elif isinstance(node, ast.Constant) and node.value == "_world":
            found.append(f"line {node.lineno}: spells '_world'")
    return found


def test_the_fenced_folders_hold_modules():
    names = {path.relative_to(ROOT).as_posix() for path in _fenced_modules()}
    assert {"supervisor/run.py", "supervisor/tick/loop.py",
            "plugins/sim/operator/core.py", "plugins/sim/operator/pickplace.py"} <= names


@pytest.mark.parametrize("path", _fenced_modules(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_no_supervisor_or_operator_module_names_the_world(path):
    assert _violations(path) == []


def test_the_scan_catches_a_reach_for_the_world(tmp_path):
    leak = tmp_path / "leak.py"
    leak.write_text("from dualtip.plugins.sim.world import World\n"
                    "def peek(rig):\n    return rig._world, getattr(rig, '_world')\n")
    assert len(_violations(leak)) == 4


def test_setup_has_no_truth_field():
    assert {f.name for f in dataclasses.fields(Setup)} == {"rig", "haptic", "console", "clock",
                                                          "duration", "close"}


# -- dynamic: nothing reachable from what the supervisor and operator hold ----------------


_LEAVES = (str, bytes, int, float, complex, bool, type(None), type, types.ModuleType,
           np.ndarray, np.generic, np.random.Generator, range, slice)


def _public_neighbours(obj):
    """What ``obj`` hands out without a private name: attributes, items, a bound method's
    object, a function's closure and attributes (not its module's globals)."""
    if isinstance(obj, dict):
        yield from obj.keys()
        yield from obj.values()
        return
    if isinstance(obj, list | tuple | set | frozenset | deque):
        yield from obj
        return
    if isinstance(obj, functools.partial):
        yield obj.func
        yield from obj.args
        yield from obj.keywords.values()
        return
    if isinstance(obj, types.MethodType):
        yield obj.__self__
        obj = obj.__func__
    if isinstance(obj, types.FunctionType):
        for cell in obj.__closure__ or ():
            yield cell.cell_contents
        yield from vars(obj).values()
        return
    names = set(getattr(obj, "__dict__", {}))
    for cls in type(obj).__mro__:
        names.update(getattr(cls, "__slots__", ()))
    for name in names:
        if name.startswith("_"):
            continue
        try:
            yield getattr(obj, name)
        except AttributeError:
            continue


def reachable_truth(*roots) -> list[str]:
    """Paths from ``roots`` to any object of ``TRUTH``, following public names only."""
    seen, found = set(), []
    queue = deque((root, type(root).__name__) for root in roots)
    while queue:
        obj, path = queue.popleft()
        if id(obj) in seen or isinstance(obj, _LEAVES):
            continue
        seen.add(id(obj))
        if isinstance(obj, TRUTH):
            found.append(f"{path} is a {type(obj).__name__}")
            continue
        queue.extend((child, f"{path} → {type(child).__name__}")
                     for child in _public_neighbours(obj))
    return found


@pytest.fixture(scope="module")
def prepared():
    return prepare(RunOptions(protocol=PICK_PLACE))


def test_the_walk_finds_the_world_where_it_is_public(prepared):
    assert reachable_truth(prepared.evaluator)
    assert not reachable_truth(prepared.setup.console.microscope)
    leaky = prepare(RunOptions(protocol=PICK_PLACE))
    leaky.setup.console.witness = leaky.evaluator.world.witness  # the old scoring hook
    assert reachable_truth(leaky.setup) == ["Setup → SimOperator → method → World is a World"]


@pytest.mark.parametrize("part", ["setup", "supervisor", "loop"])
def test_nothing_the_loop_holds_reaches_the_truth(prepared, part):
    assert reachable_truth(getattr(prepared, part)) == []


def test_stepping_and_recording_a_run_keep_the_fence(tmp_path):
    """``dualtip step`` wraps the setup's clock around a stepper, ``--record`` the console
    and the loop's observers around a recorder; both are made from the whole run."""
    run = prepare(RunOptions(protocol=PICK_PLACE))
    recorder = RunRecorder(run, tmp_path / "run.h5")
    run.setup.clock = SteppingClock(run.setup.clock, Stepper(run, lambda: None, io.StringIO()))
    assert reachable_truth(run.setup, run.supervisor, run.loop) == []
    recorder.close({})


def test_the_operator_holds_the_map_a_microscope_and_knobs(prepared):
    operator = prepared.setup.console
    assert isinstance(operator.microscope, Microscope)
    assert isinstance(operator.controls, Controls)
    public = {name for name in dir(operator.controls) if not name.startswith("_")}
    assert public == {"move_tip", "coarse_clearance", "coarse_height"}
    assert not hasattr(operator, "witness")
    assert not hasattr(prepared.setup.rig, "world")
    assert not hasattr(prepared.setup, "truth")


# -- a run does not depend on its evaluator ------------------------------------------------


class Tripwire:
    """An evaluator any access to which fails the run."""

    def __getattribute__(self, name):
        raise AssertionError(f"the run read its evaluator ({name})")


def _run(protocol: Path, evaluator=...):
    run = prepare(RunOptions(protocol=protocol))
    if evaluator is not ...:
        run.evaluator = evaluator
    run.loop.run()
    return run


@pytest.fixture(scope="module")
def pyramid():
    return _run(PYRAMID)


def test_the_pyramid_runs_the_same_with_its_evaluator_fenced_off(pyramid):
    fenced = _run(PYRAMID, Tripwire())
    assert pyramid.supervisor.state == "done"
    assert fenced.supervisor.state == pyramid.supervisor.state
    assert fenced.loop.stats.ticks == pyramid.loop.stats.ticks
    assert fenced.loop.stats.sim_time_s == pyramid.loop.stats.sim_time_s
    assert [event[1:] for event in fenced.events] == [event[1:] for event in pyramid.events]
    assert [t.outcome for t in fenced.supervisor.run.tasks] == ["placed", "placed", "pushed",
                                                                "placed"]


def test_without_an_evaluator_the_pyramid_ends_alike_and_its_summary_has_no_truth(pyramid):
    bare = _run(PYRAMID, None)
    summary, full = summarise(bare), summarise(pyramid)
    assert (summary["final_state"], summary["ticks"]) == (full["final_state"], full["ticks"])
    for task, scored in zip(summary["tasks"], full["tasks"], strict=True):
        assert TRUTH_FIELDS.isdisjoint(task)
        assert set(scored) >= TRUTH_FIELDS
        assert task == {k: v for k, v in scored.items()
                        if k not in TRUTH_FIELDS | OPTIONAL_TRUTH}


def test_a_rig_without_truth_gives_no_evaluator():
    run = prepare(RunOptions(protocol=PICK_PLACE, rig="null", max_time=0.05))
    run.loop.run()
    assert run.evaluator is None
    assert all(TRUTH_FIELDS.isdisjoint(task) for task in summarise(run)["tasks"])
