"""Invalid protocols always exit 2 with a message naming the file and the key, never a
traceback: a hand-written corpus (wrong types, unknown keys, missing spheres, impossible
targets) through ``dualtip validate`` and ``dualtip run``, and seeded random mutations."""

import copy
import random
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from dualtip.supervisor.cli.main import main

ROOT = Path(__file__).resolve().parents[1]


def base() -> dict:
    """A valid protocol: two spheres 20 µm apart, one pick-and-place."""
    return {
        "name": "fuzz",
        "rig": str(ROOT / "config" / "rig.yaml"),
        "sim": str(ROOT / "config" / "sim.yaml"),
        "scene": {"spheres": [
            {"id": "s1", "position": ["0 um", "0 um"], "radius": "2.5 um"},
            {"id": "s2", "position": ["20 um", "0 um"], "radius": "2.5 um"},
        ]},
        "tasks": [{"kind": "pick_place", "sphere": "s1", "target": ["10 um", "4 um"]}],
    }


def sphere(d, i):
    return d["scene"]["spheres"][i]


def task(d):
    return d["tasks"][0]


# (id, mutation, key the message must name)
CORPUS = [
    ("unknown-top-key", lambda d: d.update(colour="red"), "colour"),
    ("missing-name", lambda d: d.pop("name"), "name"),
    ("name-is-list", lambda d: d.update(name=[1, 2]), "name"),
    ("seed-not-int", lambda d: d.update(seed="many"), "seed"),
    ("plugins-not-list", lambda d: d.update(plugins=5), "plugins"),
    ("plugin-missing", lambda d: d.update(plugins=["no_such_plugin"]), "plugins.0"),
    ("plugin-bad-name", lambda d: d.update(plugins=["..x"]), "plugins.0"),
    ("missing-scene", lambda d: d.pop("scene"), "scene"),
    ("scene-null", lambda d: d.update(scene=None), "scene"),
    ("no-spheres", lambda d: d["scene"].update(spheres=[]), "scene.spheres"),
    ("spheres-mapping", lambda d: d["scene"].update(spheres={"a": 1}), "scene.spheres"),
    ("radius-negative", lambda d: sphere(d, 0).update(radius="-1 um"),
     "scene.spheres.0.radius"),
    ("radius-wrong-unit", lambda d: sphere(d, 0).update(radius="2.5 kg"),
     "scene.spheres.0.radius"),
    ("radius-list", lambda d: sphere(d, 0).update(radius=[1]), "scene.spheres.0.radius"),
    ("position-4d", lambda d: sphere(d, 0).update(position=[1, 2, 3, 4]),
     "scene.spheres.0.position"),
    ("position-text", lambda d: sphere(d, 0).update(position="here"),
     "scene.spheres.0.position"),
    ("sphere-unknown-key", lambda d: sphere(d, 1).update(colour="red"),
     "scene.spheres.1.colour"),
    ("sphere-missing-id", lambda d: sphere(d, 1).pop("id"), "scene.spheres.1.id"),
    ("duplicate-id", lambda d: sphere(d, 1).update(id="s1"), "scene.spheres.1.id"),
    ("spheres-overlap", lambda d: sphere(d, 1).update(position=["3 um", "0 um"]),
     "scene.spheres.1.position"),
    ("sphere-floats", lambda d: sphere(d, 1).update(position=["20 um", "0 um", "9 um"]),
     "scene.spheres.1.position"),
    ("sphere-underground", lambda d: sphere(d, 1).update(position=["20 um", "0 um", "1 um"]),
     "scene.spheres.1.position"),
    ("missing-tasks", lambda d: d.pop("tasks"), "tasks"),
    ("no-tasks", lambda d: d.update(tasks=[]), "tasks"),
    ("tasks-text", lambda d: d.update(tasks="all"), "tasks"),
    ("unknown-kind", lambda d: task(d).update(kind="teleport"), "tasks.0"),
    ("missing-kind", lambda d: task(d).pop("kind"), "tasks.0"),
    ("missing-sphere-key", lambda d: task(d).pop("sphere"), "tasks.0.sphere"),
    ("unknown-sphere", lambda d: task(d).update(sphere="s9"), "tasks.0.sphere"),
    ("target-3d", lambda d: task(d).update(target=[1, 2, 3]), "tasks.0.target"),
    ("target-text", lambda d: task(d).update(target="there"), "tasks.0.target"),
    ("target-beyond-travel-x", lambda d: task(d).update(target=["40 um", "0 um"]),
     "tasks.0.target.0"),
    ("target-beyond-travel-y", lambda d: task(d).update(target=["0 um", "-26 um"]),
     "tasks.0.target.1"),
    ("target-onto-sphere", lambda d: task(d).update(target=["18 um", "0 um"]),
     "tasks.0.target"),
    ("place-on-nothing", lambda d: task(d).update(place_on="spheres"), "tasks.0.place_on"),
    ("place-on-ceiling", lambda d: task(d).update(place_on="ceiling"), "tasks.0.place_on"),
    ("feedback-unknown", lambda d: task(d).update(feedback="magic"), "tasks.0.feedback"),
    ("k_z-negative", lambda d: task(d).update(k_z="-1 N/m"), "tasks.0.k_z"),
    ("confirm-maybe", lambda d: task(d).update(confirm="maybe"), "tasks.0.confirm"),
    ("push-with-feedback", lambda d: task(d).update(kind="push", feedback="feel"),
     "tasks.0.feedback"),
    ("task-unknown-key", lambda d: task(d).update(speed="fast"), "tasks.0.speed"),
    ("coupling-unknown-group", lambda d: task(d).update(couplings={"nowhere.x.x": "null"}),
     "tasks.0.couplings.nowhere.x.x"),
    ("coupling-unknown-leaf", lambda d: task(d).update(couplings={"coarse.fly.x": "null"}),
     "tasks.0.couplings.coarse.fly.x"),
    ("coupling-unknown-axis", lambda d: task(d).update(couplings={"coarse.place.w": "null"}),
     "tasks.0.couplings.coarse.place.w"),
    ("coupling-unknown-name", lambda d: task(d).update(couplings={"coarse.place.x": "nope"}),
     "tasks.0.couplings.coarse.place.x"),
    ("rig-missing-file", lambda d: d.update(rig="nope.yaml"), "rig"),
    ("sim-missing-file", lambda d: d.update(sim="nope.yaml"), "sim"),
    ("rig-override-unknown", lambda d: d.update(rig_overrides={"couplingz": 1}),
     "rig_overrides.couplingz"),
    ("rig-override-bad-value", lambda d: d.update(rig_overrides={"couplings": {"k_x": "abc"}}),
     "rig_overrides.couplings.k_x"),
    ("rig-override-not-mapping", lambda d: d.update(rig_overrides=5), "rig_overrides"),
    ("sim-override-unknown", lambda d: d.update(sim_overrides={"bogus": 1}),
     "sim_overrides.bogus"),
    ("sim-override-bad-value",
     lambda d: d.update(sim_overrides={"tapping": {"free_amplitude": "-1 um"}}),
     "sim_overrides.tapping.free_amplitude"),
    ("integer-key", lambda d: d.update({1: 2}), "1"),
]


def write(tmp_path: Path, name: str, data) -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False) if not isinstance(data, str)
                    else data, encoding="utf-8")
    return path


def mutated(mutation) -> dict:
    data = base()
    mutation(data)
    return data


def cli(args, capsys) -> tuple[int, str]:
    status = main(args)
    return status, capsys.readouterr().err


def test_base_protocol_is_valid(tmp_path, capsys):
    status, err = cli(["validate", str(write(tmp_path, "base", base()))], capsys)
    assert (status, err) == (0, "")


@pytest.mark.parametrize("command", ["validate", "run"])
@pytest.mark.parametrize(("name", "mutation", "key"), CORPUS, ids=[c[0] for c in CORPUS])
def test_invalid_protocol_names_file_and_key(tmp_path, capsys, command, name, mutation, key):
    path = write(tmp_path, name, mutated(mutation))
    status, err = cli([command, str(path)], capsys)
    assert status == 2
    assert err.startswith(f"dualtip: error: {path}:")
    assert f": {key}: " in err
    assert "Traceback" not in err


@pytest.mark.parametrize(("name", "text"), [
    ("top-level-list", "- 1\n- 2\n"),
    ("empty-file", ""),
    ("bad-syntax", "name: [unclosed\n"),
    ("tab-indent", "name: x\n\tscene: 1\n"),
], ids=lambda v: v if "\n" not in v and len(v) < 20 else "")
def test_unreadable_protocol_names_file(tmp_path, capsys, name, text):
    path = write(tmp_path, name, text)
    status, err = cli(["validate", str(path)], capsys)
    assert status == 2
    assert err.startswith(f"dualtip: error: {path}")
    assert "Traceback" not in err


JUNK = [None, 0, -1, 3.5, "", "x", "1e9 um", [], [1], ["a", "b"], {}, {"a": 1}, True]


def _leaves(node, path=()):
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _leaves(value, (*path, key))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield from _leaves(value, (*path, index))
    yield path


def _replace(data, path, value):
    if not path:
        return value
    node = data
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value
    return data


def random_mutations(count: int, seed: int = 5):
    """Seeded mutations: one node of the valid protocol replaced by junk."""
    rng = random.Random(seed)
    paths = [p for p in _leaves(base()) if p and p[0] not in ("rig", "sim")]
    for _ in range(count):
        path = rng.choice(paths)
        yield path, _replace(copy.deepcopy(base()), path, copy.deepcopy(rng.choice(JUNK)))


@pytest.mark.parametrize("index", range(4), ids=lambda i: f"batch{i}")
def test_random_mutations_exit_0_or_2_with_location(tmp_path, capsys, index):
    mutations = list(random_mutations(120))[index * 30:(index + 1) * 30]
    for number, (path, data) in enumerate(mutations):
        file = write(tmp_path, f"m{number}", data)
        status, err = cli(["validate", str(file)], capsys)
        assert status in (0, 2), (path, data)
        if status == 2:
            assert err.startswith(f"dualtip: error: {file}:"), (path, err)
            assert "Traceback" not in err


@pytest.mark.parametrize(("name", "mutation", "key"),
                         [c for c in CORPUS if c[0] in ("unknown-sphere", "sim-override-unknown",
                                                        "target-beyond-travel-x")],
                         ids=lambda v: v if isinstance(v, str) and "." not in v else "")
def test_invalid_protocol_in_a_subprocess(tmp_path, name, mutation, key):
    path = write(tmp_path, name, mutated(mutation))
    code = "import sys; from dualtip.supervisor.cli.main import main; sys.exit(main(sys.argv[1:]))"
    result = subprocess.run([sys.executable, "-c", code, "run", str(path)], cwd=ROOT,
                            capture_output=True, text=True, timeout=60,
                            env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert result.returncode == 2
    assert f"{path}:" in result.stderr and f": {key}: " in result.stderr
    assert "Traceback" not in result.stderr
