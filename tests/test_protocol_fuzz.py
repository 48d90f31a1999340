"""Fuzzed protocol documents: the loader raises InputError or succeeds, never anything else;
through ``dualtip run`` a bad document exits 2 with a message naming the file, no traceback.

The campaign (``hostile``): ≥ 2000 hostile protocols, configurations and plugin modules
through ``dualtip validate`` (and a few through ``run`` with a tiny time limit), in-process:
exit 0 or 2, never a traceback, ``file:line`` on every message, ≤ 2 s and ≤ 200 MB each."""

import contextlib
import io
import itertools
import re
import resource
import sys
import tempfile
import time
import traceback
from pathlib import Path

import hostile
import pytest
import yaml
from dualtip.supervisor.cli.main import main
from dualtip.supervisor.inputs.protocol import load_protocol
from dualtip.supervisor.inputs.yaml_lines import InputError
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]
BASE = yaml.safe_load((ROOT / "protocols" / "pick_place.yaml").read_text(encoding="utf-8"))
BASE["rig"] = str(ROOT / "config" / "rig.yaml")
BASE["sim"] = str(ROOT / "config" / "sim.yaml")
PROFILE = settings(max_examples=120, derandomize=True, deadline=None,
                   suppress_health_check=[HealthCheck.too_slow])
DIRECTORY = Path(tempfile.mkdtemp(prefix="dualtip-fuzz-"))

scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-(10**20), 10**20),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8),
    st.sampled_from(["1 um", "3 N", "pick_place", "push", "s1", "s9", "-5 mm", "1e-3 s", "nan"]),
)
documents = st.recursive(
    scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=4),
                            st.dictionaries(st.one_of(st.text(max_size=6), st.integers()),
                                            inner, max_size=4)),
    max_leaves=20,
)
REQUIRED = ("name", "scene", "tasks")


def _parent(document, path):
    node = document
    for part in path[:-1]:
        node = node[part]
    return node


@st.composite
def mutated(draw):
    """The shipped protocol with a key deleted, a value replaced or an unknown key added."""
    document = yaml.safe_load(yaml.safe_dump(BASE))
    candidates = [p for p in hostile.paths(document) if p]
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(candidates))
        try:
            parent = _parent(document, path)
            key = path[-1]
            action = draw(st.sampled_from(["delete", "replace", "unknown"]))
            if action == "delete":
                del parent[key]
            elif action == "replace":
                parent[key] = draw(documents)
            elif isinstance(parent, dict):
                parent[draw(st.text(min_size=1, max_size=6))] = draw(scalars)
        except (KeyError, IndexError, TypeError):
            continue
    overrides = draw(st.sampled_from([None, "rig_overrides", "sim_overrides"]))
    if overrides and isinstance(document, dict):
        document[overrides] = {draw(st.sampled_from(["safety", "haptic", "rate", "tapping"])):
                               draw(documents)}
    return document


def write(document) -> Path:
    path = DIRECTORY / "protocol.yaml"
    path.write_text(yaml.safe_dump(document, allow_unicode=True), encoding="utf-8")
    return path


def loads_or_input_error(document) -> None:
    path = write(document)
    try:
        load_protocol(path)
    except InputError as exc:
        assert str(exc).startswith(exc.path) and exc.path.endswith(".yaml")


@PROFILE
@given(documents)
def test_random_documents_only_raise_input_error(document):
    loads_or_input_error(document)


@PROFILE
@given(mutated())
def test_mutated_protocol_only_raises_input_error(document):
    loads_or_input_error(document)


@pytest.mark.parametrize("key", REQUIRED)
def test_missing_required_key_is_named(key):
    document = dict(BASE)
    document.pop(key)
    with pytest.raises(InputError) as error:
        load_protocol(write(document))
    assert (error.value.key, error.value.message) == (key, "required key is missing")


@settings(max_examples=25, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(mutated())
def test_dualtip_run_on_a_mutated_protocol_never_tracebacks(document):
    path = write(document)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(["run", str(path), "--max-time", "0.2", "--json"])
    assert status in (0, 1, 2)
    if status == 2:
        assert err.getvalue().startswith("dualtip: error: /")  # names the file (and key)
        assert ".yaml" in err.getvalue()


def test_task_sphere_missing_from_the_scene_is_an_input_error():
    document = yaml.safe_load(yaml.safe_dump(BASE))
    document["tasks"][0]["sphere"] = "s9"
    with pytest.raises(InputError) as error:
        load_protocol(write(document))
    assert error.value.key == "tasks.0.sphere"
    assert "'s9'" in error.value.message


# -- the campaign: hostile protocols, configurations and plugins through the CLI ---------

CAMPAIGN = DIRECTORY / "campaign"
CAMPAIGN.mkdir()
LOCATED = re.compile(r"^dualtip: (error|warning): (?P<path>[^:]+):(?P<line>\d+): ")
PER_INPUT_S = 2.0
PER_INPUT_BYTES = 200 * 2**20


def campaign(examples: int):
    return settings(max_examples=examples, derandomize=True, deadline=None, database=None,
                    suppress_health_check=list(HealthCheck))


def peak_rss() -> int:
    """Peak resident memory of this process, bytes (Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def cli(args: list[str], files: set[Path], statuses=(0, 2)) -> int:
    """Run ``dualtip ARGS`` in-process: it exits with one of ``statuses`` within the time and
    memory per input, never raises, and every message it writes names one of ``files`` and a
    line."""
    out, err = io.StringIO(), io.StringIO()
    started, memory = time.process_time(), peak_rss()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            status = main(args)
    except BaseException:  # the property: nothing escapes main
        pytest.fail(f"dualtip {' '.join(args)} raised:\n{traceback.format_exc()}")
    assert time.process_time() - started < PER_INPUT_S  # CPU time: a loaded machine is slow
    assert peak_rss() - memory < PER_INPUT_BYTES
    assert status in statuses, err.getvalue()
    for line in err.getvalue().split("\n")[:-1]:
        located = LOCATED.match(line)
        assert located, line
        assert Path(located["path"]) in files, line
    return status


def write_input(name: str, content: str | bytes) -> Path:
    path = CAMPAIGN / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    return path


@campaign(1700)  # with the 400 configuration draws: 2100 generated protocols a run
@given(hostile.hostile_yaml(hostile.PROTOCOLS))
def test_validate_on_a_hostile_protocol_exits_0_or_2_with_locations(content):
    path = write_input("protocol.yaml", content)
    cli(["validate", str(path)], {path, hostile.ROOT / "config" / "rig.yaml",
                                  hostile.ROOT / "config" / "sim.yaml"})


@campaign(400)
@given(st.sampled_from(["rig", "sim"]), st.data())
def test_validate_on_a_hostile_configuration_exits_0_or_2_with_locations(which, data):
    config = write_input(f"{which}.yaml", data.draw(hostile.hostile_yaml(
        {which: hostile.CONFIGS[which]})))
    protocol = dict(hostile.PROTOCOLS["pick_place"], **{which: str(config)})
    path = write_input("protocol.yaml", yaml.safe_dump(protocol, sort_keys=False))
    cli(["validate", str(path)], {path, config, hostile.ROOT / "config" / "rig.yaml",
                                  hostile.ROOT / "config" / "sim.yaml"})


PLUGINS = itertools.count()


@campaign(250)
@given(hostile.hostile_plugins())
def test_validate_with_a_hostile_plugin_exits_0_or_2_with_locations(source):
    number = next(PLUGINS)
    plugin = write_input(f"plugin{number}.py", source)
    try:
        cli(["validate", str(ROOT / "protocols" / "pick_place.yaml"), "--plugin", str(plugin)],
            {plugin})
    finally:
        sys.modules.pop(f"dualtip_plugin_plugin{number}", None)


@campaign(40)
@given(hostile.hostile_yaml(hostile.PROTOCOLS), st.one_of(st.none(), hostile.hostile_plugins()))
def test_run_with_a_tiny_time_limit_never_tracebacks(content, source):
    path = write_input("run.yaml", content)
    args = ["run", str(path), "--max-time", "0.05", "--json"]
    files = {path, hostile.ROOT / "config" / "rig.yaml", hostile.ROOT / "config" / "sim.yaml"}
    number = next(PLUGINS)
    if source is not None:
        plugin = write_input(f"plugin{number}.py", source)
        args += ["--plugin", str(plugin)]
        files.add(plugin)
    try:
        cli(args, files, statuses=(0, 1, 2))
    finally:
        sys.modules.pop(f"dualtip_plugin_plugin{number}", None)
