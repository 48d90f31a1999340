"""The docs say what the code does: README.md's protocol example runs as claimed, its
commands run, the step transcript it shows is what ``dualtip step`` prints, and every
"method §N" cited names a section of docs/method.md."""

from __future__ import annotations

import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
CODE = "import sys; from dualtip.supervisor.cli.main import main; sys.exit(main(sys.argv[1:]))"


def blocks(text: str, language: str) -> list[str]:
    """The fenced code blocks of ``text`` written in ``language`` ("" for none)."""
    found, current, fence = [], None, ""
    for line in text.splitlines(keepends=True):
        if line.startswith("```"):
            if current is None:
                current, fence = [], line[3:].strip()
            else:
                if fence == language:
                    found.append("".join(current))
                current = None
        elif current is not None:
            current.append(line)
    return found


def dualtip(*argv: str, stdin: str | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", CODE, *argv], input=stdin, text=True,
                          capture_output=True, timeout=120, cwd=ROOT)


def test_the_protocol_example_places_its_sphere_within_50_nm(tmp_path):
    (example,) = blocks(README, "yaml")
    protocols = tmp_path / "protocols"
    protocols.mkdir()
    (tmp_path / "config").symlink_to(ROOT / "config")
    path = protocols / "example.yaml"
    path.write_text(example)
    assert "k_z: 5e5 N/m" in example  # the rig's scale (config/rig.yaml: 1e6 N/m)
    result = dualtip("run", str(path), "--json")
    assert result.returncode == 0, result.stderr
    (task,) = json.loads(result.stdout.splitlines()[-1])["tasks"]
    assert task["outcome"] == "placed" and task["error_nm"] < 50


def test_the_quick_start_commands_run():
    commands = [line for block in blocks(README, "sh") for part in line_parts(block)
                for line in [part] if line.startswith("dualtip ")]
    assert commands == ["dualtip run protocols/pick_place.yaml"]
    for command in commands:
        result = dualtip(*shlex.split(command)[1:])
        assert result.returncode == 0, result.stderr
        assert "pick_place s1: placed" in result.stdout


def line_parts(block: str) -> list[str]:
    """Each command of a shell block (``a && b`` is two)."""
    return [part.strip() for line in block.splitlines() for part in line.split("&&")]


def test_the_step_transcript_is_what_step_prints():
    (transcript,) = [b for b in blocks(README, "") if b.startswith("== ")]
    pipe = re.search(r"`printf '([^']*)' \| dualtip step (\S+)`, third stop", README)
    commands, protocol = pipe.group(1).replace("\\n", "\n"), pipe.group(2)
    out = dualtip("step", protocol, stdin=commands).stdout
    assert transcript.strip() in out


def test_the_piped_step_example_ends_with_its_summary():
    command = re.search(r"`printf '(next\\ncontinue\\n)' \| dualtip step (\S+) --json`", README)
    result = dualtip("step", command.group(2), "--json",
                     stdin=command.group(1).replace("\\n", "\n"))
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout.splitlines()[-1])["final_state"] == "done"


SOURCES = [p for pattern in ("*.md", "docs/*.md", "examples/*/README.md", "benchmarks/*.md",
                             "supervisor/**/*.py", "plugins/**/*.py")
           for p in sorted(ROOT.glob(pattern))]


def test_the_method_cited_is_in_the_repository():
    sections = set(re.findall(r"^## §(\d)", (ROOT / "docs" / "method.md").read_text(), re.M))
    cited = {(p.relative_to(ROOT).as_posix(), n) for p in SOURCES
             for n in re.findall(r"(?:SPEC|method) §(\d)", p.read_text())}
    assert cited and {n for _, n in cited} <= sections


@pytest.mark.parametrize("path", ["README.md", "docs/hardware.md", "benchmarks/README.md",
                                  "supervisor/bench/guide.py", "supervisor/bench/pyramid.py"])
def test_docs_and_help_texts_cite_the_method_page_not_a_missing_spec(path):
    assert "SPEC" not in (ROOT / path).read_text()
