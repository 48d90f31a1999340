"""Plan checks (``dualtip.supervisor.inputs.validate``) and ``dualtip validate``: possible plans
pass, impossible ones are refused with the file, line and key of the offending entry."""

import math
from pathlib import Path
from types import SimpleNamespace

import pytest
import yaml
from dualtip.plugins.phases.pickplace import PICKPLACE
from dualtip.supervisor.cli.main import main
from dualtip.supervisor.inputs.protocol import load_protocol
from dualtip.supervisor.inputs.validate import CONTACT_TOLERANCE, PlanError, check_request
from dualtip.supervisor.inputs.yaml_lines import InputError
from dualtip.supervisor.machine.overrides import with_overrides

ROOT = Path(__file__).resolve().parents[1]
R = 2.5e-6  # sphere radius, m
UM = 1e-6


def sphere(id_, x, y, z=None, radius=R):
    position = [x, y] if z is None else [x, y, z]
    return {"id": id_, "position": position, "radius": radius}


def pick(id_, x, y, **extra):
    return {"kind": "pick_place", "sphere": id_, "target": [x, y], **extra}


def write(tmp_path, spheres, tasks, **extra) -> Path:
    data = {"name": "plan", "rig": str(ROOT / "config" / "rig.yaml"),
            "sim": str(ROOT / "config" / "sim.yaml"), "scene": {"spheres": spheres},
            "tasks": tasks, **extra}
    path = tmp_path / "plan.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def errors(path) -> list[InputError]:
    try:
        load_protocol(path)
    except PlanError as exc:
        return exc.errors
    return []


def triangle():
    """Three touching spheres on the substrate and the pocket on top of them (m)."""
    h = 2 * R * math.sqrt(3) / 2
    base = [sphere("a", 0.0, 0.0), sphere("b", 2 * R, 0.0), sphere("c", R, h)]
    top = (R, h / 3, R + 2 * R * math.sqrt(2 / 3))
    return base, top


@pytest.mark.parametrize("gap", [0.0, CONTACT_TOLERANCE * 0.9, -CONTACT_TOLERANCE * 0.9],
                         ids=["touching", "just-apart", "just-pressed"])
def test_touching_spheres_are_allowed(tmp_path, gap):
    spheres = [sphere("a", 0.0, 0.0), sphere("b", 2 * R + gap, 0.0)]
    assert errors(write(tmp_path, spheres, [pick("a", -10 * UM, 0.0)])) == []


def test_sphere_resting_in_the_pocket_of_three_is_allowed(tmp_path):
    base, top = triangle()
    assert errors(write(tmp_path, [*base, sphere("d", *top)], [pick("a", -10 * UM, 0.0)])) == []


def test_sphere_just_above_the_pocket_floats(tmp_path):
    base, (x, y, z) = triangle()
    found = errors(write(tmp_path, [*base, sphere("d", x, y, z + 0.2 * UM)],
                         [pick("a", -10 * UM, 0.0)]))
    assert [e.key for e in found] == ["scene.spheres.3.position"]
    assert "floats" in found[0].message


def test_placing_on_spheres_needs_a_sphere_underneath(tmp_path):
    base, (x, y, _) = triangle()
    spheres = [*base, sphere("d", 20 * UM, 0.0)]
    assert errors(write(tmp_path, spheres, [pick("d", x, y, place_on="spheres")])) == []
    found = errors(write(tmp_path, spheres, [pick("d", 15 * UM, 0.0, place_on="spheres")]))
    assert [e.key for e in found] == ["tasks.0.place_on"]


def test_a_task_starts_where_the_previous_one_left_the_sphere(tmp_path):
    spheres = [sphere("a", 0.0, 0.0), sphere("b", 10 * UM, 10 * UM)]
    found = errors(write(tmp_path, spheres, [pick("a", 20 * UM, 0.0), pick("a", -10 * UM, 0.0)]))
    assert [e.key for e in found] == ["tasks.1.target.0"]
    assert "-30 µm" in found[0].message and "±25 µm" in found[0].message


def test_a_target_may_take_the_place_a_sphere_has_left(tmp_path):
    spheres = [sphere("a", 0.0, 0.0), sphere("b", 10 * UM, 0.0)]
    tasks = [pick("b", 10 * UM, 10 * UM), pick("a", 10 * UM, 0.0)]
    assert errors(write(tmp_path, spheres, tasks)) == []
    tasks = [pick("b", 10 * UM, 10 * UM), pick("a", 10 * UM, 8 * UM)]
    assert [e.key for e in errors(write(tmp_path, spheres, tasks))] == ["tasks.1.target"]


def test_every_error_is_reported_with_its_line(tmp_path, capsys):
    spheres = [sphere("a", 0.0, 0.0), sphere("a", 1 * UM, 0.0)]
    path = write(tmp_path, spheres, [pick("zz", 0.0, 0.0), pick("a", 30 * UM, 0.0)])
    assert main(["validate", str(path)]) == 2
    lines = capsys.readouterr().err.splitlines()
    keys = [line.split(": ")[3] for line in lines]
    assert keys == ["scene.spheres.1.id", "scene.spheres.1.position", "tasks.0.sphere",
                    "tasks.1.target.0"]
    text = path.read_text().splitlines()
    for line in lines:
        number = int(line.split(": ")[2].rsplit(":", 1)[1])
        assert text[number - 1].strip(), line


def test_valid_protocol_reports_ok(capsys):
    assert main(["validate", str(ROOT / "protocols" / "pick_place.yaml")]) == 0
    assert ": ok: 'pick and place one sphere', 1 task(s), 1 sphere(s)" in capsys.readouterr().out


def test_inline_rig_override_error_names_the_protocol(tmp_path, capsys):
    path = write(tmp_path, [sphere("a", 0.0, 0.0)], [pick("a", 1 * UM, 0.0)],
                 rig_overrides={"haptic": {"force_limit": "5 N"}})
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}:" in err and "rig_overrides.haptic.force_limit" in err


def test_error_in_a_replacement_rig_file_names_that_file(tmp_path, capsys):
    rig = tmp_path / "rig.yaml"
    rig.write_text((ROOT / "config" / "rig.yaml").read_text().replace("rate:", "rates:"))
    path = write(tmp_path, [sphere("a", 0.0, 0.0)], [pick("a", 1 * UM, 0.0)])
    assert main(["validate", str(path), "--config", str(rig)]) == 2
    assert f"{rig}:" in capsys.readouterr().err


def test_adapter_without_validate_is_not_checked():
    def factory(rig, request):
        raise AssertionError("built")

    assert check_request(factory, None, None) is None


@pytest.mark.parametrize(("field", "overrides", "key", "message"), [
    ("couplings", {"nowhere.lowerI.z": "null"}, "couplings.nowhere.lowerI.z",
     "no group 'nowhere' in a pick_place task; its groups: coarse, alignI"),
    ("couplings", {"coarse.hover.z": "null"}, "couplings.coarse.hover.z",
     "no leaf 'hover' in group 'coarse'; its leaves: place, level, lowerII"),
    ("couplings", {"coarse.lowerI.w": "null"}, "couplings.coarse.lowerI.w",
     "axis 'w' is not one of x, y, z (write GROUP.LEAF.AXIS)"),
    ("detectors", {"push.push": ["lost"]}, "detectors.push.push",
     "no group 'push' in a pick_place task"),
    ("detectors", {"pickplace.G": ["lost"]}, "detectors.pickplace.G",
     "no leaf 'G' in group 'pickplace'"),
    ("detectors", {"pickplace.F": ["placed", "placed"]}, "detectors.pickplace.F.1",
     "detector 'placed' is already active in pickplace.F"),
    ("detectors", {"coarse.lowerI": ["surface"]}, "detectors.coarse.lowerI.0",
     "detector 'surface' is already active in coarse.lowerI"),
    ("detectors", {"coarse.lowerI": ["sonar"]}, "detectors.coarse.lowerI.0",
     "unknown detector 'sonar'; available: back, descend"),
], ids=["coupling-group", "coupling-leaf", "coupling-axis", "detector-group", "detector-leaf",
        "detector-twice", "detector-the-leaf-has", "detector-unknown"])
def test_a_tasks_overrides_name_leaves_and_plugins_that_exist(tmp_path, capsys, field,
                                                               overrides, key, message):
    path = write(tmp_path, [sphere("s1", 0.0, 0.0)],
                 [pick("s1", 12 * UM, 4 * UM, **{field: overrides})])
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert f": tasks.0.{key}: {message}" in err


def test_detectors_a_task_adds_run_after_the_leafs_own():
    task = SimpleNamespace(couplings={"pickplace.DE.z": "null"},
                           detectors={"pickplace.DE": ["descend"], "pickplace.D": ["back"]})
    spec = with_overrides(PICKPLACE.leaf("DE"), "pickplace", task)
    assert spec.detectors == ("lost", "back", "placed", "descend")
    assert spec.couplings == (("z", "null"),)
    assert with_overrides(PICKPLACE.leaf("F"), "pickplace", task) == PICKPLACE.leaf("F")


def test_five_errors_print_five_lines_sorted_by_line(tmp_path, capsys):
    path = write(tmp_path, [sphere("a", 0.0, 0.0, radius=2.5), sphere("b", "20 um", "1/0 um")],
                 [pick("a", 10 * UM, 0.0, feedback="magic")], seed=-1,
                 rig_overrides={"safety": {"max_tip_force": math.inf}})
    assert main(["validate", str(path)]) == 2
    lines = capsys.readouterr().err.splitlines()
    numbers = [int(line.split(": ")[2].rsplit(":", 1)[1]) for line in lines]
    assert [line.split(": ")[3] for line in lines] == [
        "scene.spheres.0.radius", "scene.spheres.1.position.1", "tasks.0.feedback", "seed",
        "rig_overrides.safety.max_tip_force"]
    assert numbers == sorted(numbers)


def test_plain_numbers_are_metres(tmp_path, capsys):
    path = tmp_path / "plain.yaml"
    path.write_text(f"name: plain SI\nrig: {ROOT / 'config' / 'rig.yaml'}\n"
                    f"sim: {ROOT / 'config' / 'sim.yaml'}\n"
                    "scene: {spheres: [{id: a, position: [0, 0], radius: 2.5e-6}]}\n"
                    "tasks: [{kind: pick_place, sphere: a, target: [12e-6, 4e-6]}]\n")
    assert main(["validate", str(path)]) == 0
    assert load_protocol(path).protocol.tasks[0].target == (12e-6, 4e-6)
    capsys.readouterr()
    path.write_text(path.read_text().replace("radius: 2.5e-6", "radius: 2.5"))
    assert main(["validate", str(path)]) == 2
    assert "a radius of 2.5 m is out of range" in capsys.readouterr().err


def test_validate_says_which_plugin_code_it_imported(tmp_path, capsys):
    plugin = tmp_path / "lab_null.py"
    plugin.write_text("from dualtip.supervisor.hookspecs import hookimpl\n\n"
                      "@hookimpl\ndef dualtip_run_started(protocol, config):\n    pass\n")
    path = write(tmp_path, [sphere("a", 0.0, 0.0)], [pick("a", 1 * UM, 0.0)],
                 plugins=["lab_null.py"])
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out
    assert f"imported plugin module {plugin} ({plugin}): its code ran" in out
    assert "imported entry-point plugins of dualtip" in out


# -- targets relative to spheres ------------------------------------------------------------


def _located(tmp_path, target, kind="pick_place", sphere_id="c", **extra):
    """The errors of a protocol whose second task moves ``sphere_id`` to ``target``: their
    keys, messages and whether each line holds its key's last part."""
    spheres = [sphere("a", 0.0, 0.0), sphere("b", 6 * UM, 0.0), sphere("c", -8 * UM, 0.0)]
    tasks = [pick("a", 0.0, 6 * UM), {"kind": kind, "sphere": sphere_id, "target": target,
                                      **extra}]
    path = write(tmp_path, spheres, tasks)
    lines = path.read_text().splitlines()
    found = errors(path)
    return [(e.key, e.message, str(e.key.split(".")[-1]) in lines[e.line - 1]
             if not e.key.split(".")[-1].isdigit() else True) for e in found]


@pytest.mark.parametrize("target", [
    {"touching": "a", "angle": "240 deg"},
    {"touching": ["a", "b"]},
    {"touching": "b", "angle": "180 deg", "gap": "20 nm"},
], ids=["one-at-an-angle", "two", "a-sphere-not-yet-moved"])
def test_relative_targets_naming_known_spheres_validate(tmp_path, target):
    assert _located(tmp_path, target) == []


def test_a_pocket_of_three_spheres_validates_with_place_on_spheres(tmp_path):
    base, _ = triangle()
    tasks = [{"kind": "pick_place", "sphere": "d", "target": {"pocket": ["a", "b", "c"]},
              "place_on": "spheres"}]
    path = write(tmp_path, [*base, sphere("d", -12 * UM, 0.0)], tasks)
    assert errors(path) == []


@pytest.mark.parametrize(("target", "extra", "key", "message"), [
    ({"touching": "z", "angle": "240 deg"}, {}, "tasks.1.target.touching",
     "unknown sphere 'z' in the target; the scene has a, b, c"),
    ({"touching": ["a", "c"]}, {}, "tasks.1.target.touching.1",
     "the target of sphere 'c' cannot be relative to itself"),
    ({"pocket": ["a", "b", "a"]}, {"place_on": "spheres"}, "tasks.1.target.pocket.2",
     "sphere 'a' is named twice in the target"),
    ({"touching": "a"}, {}, "tasks.1.target.touching",
     "placed beside one sphere, a target needs an angle (e.g. angle: 240 deg)"),
    ({"touching": "a", "angle": "240 deg"}, {"place_on": "spheres"}, "tasks.1.place_on",
     "a touching target lies on the substrate: place_on: spheres needs [x, y] or a pocket"),
    ({"touching": "a"}, {"kind": "push"}, "tasks.1.target",
     "its line along +x passes clear of a (on the map)"),
    ({"touching": "a", "angle": "90 deg"}, {"kind": "push"}, "tasks.1.target.angle",
     "a push moves its sphere along +x on its own line: its target touches where that line "
     "meets, no angle"),
], ids=["unknown", "self", "twice", "one-without-angle", "touching-on-spheres",
        "push-line-misses", "push-with-angle"])
def test_a_bad_reference_is_located_at_its_key(tmp_path, target, extra, key, message):
    found = _located(tmp_path, target, **extra)
    assert [(k, m) for k, m, _ in found] == [(key, message)]
    assert all(on_line for _, _, on_line in found)


@pytest.mark.parametrize(("target", "key", "message"), [
    ({"touching": "a", "angle": 240}, "tasks.1.target.angle",
     "write an angle with its unit, e.g. 240 deg"),
    ({"touching": "a", "angle": "240"}, "tasks.1.target.angle",
     "'240' has no unit: write an angle with one, e.g. 240 deg"),
    ({"pocket": ["a", "b"]}, "tasks.1.target", "a pocket rests on exactly 3 spheres; got 2"),
    ({"touching": ["a", "b"], "angle": "10 deg"}, "tasks.1.target",
     "touching two spheres takes no angle: the point is fixed by both"),
    ({"near": "a"}, "tasks.1.target", "a target is [x, y], {touching: ...} or {pocket: [...]}"),
], ids=["angle-number", "angle-without-unit", "pocket-of-two", "two-with-angle", "unknown-form"])
def test_a_malformed_relative_target_is_a_schema_error_with_its_line(tmp_path, target, key,
                                                                      message):
    spheres = [sphere("a", 0.0, 0.0), sphere("b", 6 * UM, 0.0), sphere("c", -8 * UM, 0.0)]
    path = write(tmp_path, spheres, [pick("a", 0.0, 6 * UM),
                                     {"kind": "pick_place", "sphere": "c", "target": target}])
    with pytest.raises(InputError) as raised:
        load_protocol(path)
    error = raised.value
    assert (error.key, error.message) == (key, message)
    assert key.split(".")[-1] in path.read_text().splitlines()[error.line - 1]


def test_a_relative_target_is_checked_where_the_earlier_tasks_left_the_map(tmp_path):
    """Sphere a is moved next to b first; c touching a at 0° then lands on b."""
    spheres = [sphere("a", 0.0, 0.0), sphere("b", 20 * UM, 0.0), sphere("c", 8 * UM, -8 * UM)]
    tasks = [pick("a", 15 * UM, 0.0), {"kind": "pick_place", "sphere": "c",
                                       "target": {"touching": "a", "angle": "0 deg"}}]
    found = errors(write(tmp_path, spheres, tasks))
    assert [e.key for e in found] == ["tasks.1.target"]
    assert "would overlap sphere 'b'" in found[0].message


def test_map_offsets_must_name_spheres_of_the_scene(tmp_path, capsys):
    path = write(tmp_path, [sphere("a", 0.0, 0.0)], [pick("a", 5 * UM, 0.0)],
                 sim_overrides={"map_offsets": {"q": ["0.1 um", "0 um"]}})
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "sim_overrides.map_offsets.q: unknown sphere 'q'; the scene has a" in err
