"""Fuzzed protocol documents: the loader raises InputError or succeeds, never anything else;
through ``dualtip run`` a bad document exits 2 with a message naming the file, no traceback."""

import contextlib
import io
import tempfile
from pathlib import Path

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


def paths(node, prefix=()):
    """Every key path of a nested document."""
    yield prefix
    if isinstance(node, dict):
        for key, value in node.items():
            yield from paths(value, (*prefix, key))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield from paths(value, (*prefix, index))


def _parent(document, path):
    node = document
    for part in path[:-1]:
        node = node[part]
    return node


@st.composite
def mutated(draw):
    """The shipped protocol with a key deleted, a value replaced or an unknown key added."""
    document = yaml.safe_load(yaml.safe_dump(BASE))
    candidates = [p for p in paths(document) if p]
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
