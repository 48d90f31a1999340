"""The YAML loader's bounds (``dualtip.supervisor.inputs.yaml_lines``): every hostile file is one
located ``InputError``, in bounded time and memory, never a traceback."""

import time
from pathlib import Path

import pytest
import yaml
from dualtip.supervisor.cli.main import main
from dualtip.supervisor.inputs import yaml_lines
from dualtip.supervisor.inputs.yaml_lines import (
    MAX_BYTES,
    MAX_DEPTH,
    MAX_VALUES,
    InputError,
    InputErrors,
    load_yaml,
)

ROOT = Path(__file__).resolve().parents[1]
PROTOCOL = (ROOT / "protocols" / "pick_place.yaml").read_text(encoding="utf-8").replace(
    "../config/", f"{ROOT}/config/")


LOADERS = [yaml_lines._PythonLoader] + ([yaml_lines._LibyamlLoader]
                                         if yaml.__with_libyaml__ else [])


@pytest.fixture(params=LOADERS, ids=lambda loader: loader.__name__.strip("_"))
def loader(request, monkeypatch):
    """Each parser the loader can run on (libyaml's when PyYAML has it, and pure Python)."""
    monkeypatch.setattr(yaml_lines, "_LineLoader", request.param)


def write(tmp_path: Path, content: str | bytes, name: str = "doc.yaml") -> Path:
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    return path


def refusal(path: Path) -> InputError:
    with pytest.raises(InputError) as error:
        load_yaml(path)
    return error.value


def billion_laughs(levels: int) -> str:
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for level in range(1, levels):
        aliases = ", ".join([f"*a{level - 1}"] * 9)
        lines.append(f"a{level}: &a{level} [{aliases}]")
    return "\n".join(lines) + "\n"


def nested_block(depth: int) -> str:
    return "".join(f"{'  ' * level}k{level}:\n" for level in range(depth)) + "  " * depth + "1\n"


@pytest.mark.parametrize(("content", "line", "message"), [
    (b"name: x\nscene: \xff\xfe\n", 2, "not UTF-8 text (byte 0xff)"),
    (b"\x93\x00\x17binary", 1, "a binary file (NUL byte), not YAML text"),
    ("loop: &c [1, *c]\n", 1, "alias *c lies inside the collection it names"),
    ("a: 1\nloop: &m {k: *m}\n", 2, "alias *m lies inside the collection it names"),
    (nested_block(MAX_DEPTH + 5), MAX_DEPTH, f"nested deeper than {MAX_DEPTH} levels"),
    ("deep: " + "[" * 2000 + "]" * 2000 + "\n", 1, "nest"),  # libyaml's or ours
    ("a: &a [[[[[[1]]]]]]\n" + "".join(f"b{i}: &b{i} [*{'a' if i == 0 else f'b{i - 1}'}]\n"
                                       for i in range(40)), 27, "once its aliases are expanded"),
    (billion_laughs(9), 5, f"expands to more than {MAX_VALUES} values"),
], ids=["not-utf8", "binary", "self-alias", "self-alias-mapping", "deep-block", "deep-flow",
        "deep-through-aliases", "billion-laughs"])
def test_hostile_file_is_one_located_error(tmp_path, loader, content, line, message):
    error = refusal(write(tmp_path, content))
    assert error.line == line
    assert message in error.message
    assert str(error).startswith(f"{tmp_path / 'doc.yaml'}:{line}: ")


def test_billion_laughs_is_refused_before_it_is_built(tmp_path):
    path = write(tmp_path, billion_laughs(9))  # 9**9 strings once expanded
    started = time.perf_counter()
    refusal(path)
    assert time.perf_counter() - started < 1.0


def test_aliases_within_the_bounds_still_load(tmp_path, loader):
    data, _ = load_yaml(write(tmp_path, "base: &b {x: 1 um}\ncopy: *b\nmore: {<<: *b, y: 2}\n"))
    assert data == {"base": {"x": "1 um"}, "copy": {"x": "1 um"},
                    "more": {"x": "1 um", "y": 2}}


def test_file_past_the_size_cap_is_refused(tmp_path):
    error = refusal(write(tmp_path, "# padding\n" * (MAX_BYTES // 10 + 1)))
    assert "larger than 256 KiB" in error.message
    assert error.line == MAX_BYTES // 10 + 1


def test_duplicate_keys_name_both_lines(tmp_path, loader):
    path = write(tmp_path, "name: a\nseed: 1\nscene:\n  x: 1\n  x: 2\nseed: 2\n"
                           "flow: {k: 1, k: 2}\n")
    with pytest.raises(InputErrors) as error:
        load_yaml(path)
    found = [(e.line, e.key, e.message) for e in error.value.errors]
    assert found == [(5, "scene.x", "duplicate key: first written on line 4"),
                     (6, "seed", "duplicate key: first written on line 2"),
                     (7, "flow.k", "duplicate key: first written on line 7")]


def test_keys_equal_once_read_are_duplicates(tmp_path):
    with pytest.raises(InputErrors) as error:
        load_yaml(write(tmp_path, "1: a\n0x1: b\n"))
    assert error.value.errors[0].line == 2


def test_control_character_names_its_line(tmp_path, loader):
    error = refusal(write(tmp_path, "name: x\nseed: \x01\n"))
    assert (error.line, error.message.startswith("invalid YAML")) == (2, True)


@pytest.mark.parametrize("content", [
    b"\xff\xfe\x00n\x00a\x00m\x00e\x00", "loop: &c [1, *c]\n" + PROTOCOL,
    PROTOCOL + "seed: 2\n", billion_laughs(7) + PROTOCOL,
], ids=["utf16", "alias-loop", "duplicate-seed", "billion-laughs-7"])
def test_validate_exits_2_with_one_located_line(tmp_path, capsys, content):
    path = write(tmp_path, content, "protocol.yaml")
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"dualtip: error: {path}:")


def test_a_text_read_again_is_not_parsed_again_and_each_caller_gets_its_own_data(
        tmp_path, monkeypatch):
    import dualtip.supervisor.inputs.yaml_lines as yaml_lines

    parses = []
    parse = yaml_lines._parse
    monkeypatch.setattr(yaml_lines, "_parse", lambda *a: parses.append(a) or parse(*a))
    path = tmp_path / "rig.yaml"
    path.write_text("a:\n  b: [1, 2]\n")
    first, lines = yaml_lines.load_yaml(path)
    first["a"]["b"].append(3)
    again, lines_again = yaml_lines.load_yaml(path)
    assert again == {"a": {"b": [1, 2]}} and lines_again == lines
    assert len(parses) == 1
    path.write_text("a:\n  b: [1, 2, 9]\n")
    assert yaml_lines.load_yaml(path)[0] == {"a": {"b": [1, 2, 9]}}, "a changed file is read anew"
    assert len(parses) == 2
