"""Start-up stays fast: ``--help``, ``--version`` and ``validate`` import neither matplotlib nor
scipy (figures and fits import them when they draw or fit)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("matplotlib", "scipy.optimize", "scipy.interpolate", "scipy.linalg", "scipy.sparse")
REPORT = ("import json, sys\n"
          "from dualtip.supervisor.cli.main import main\n"
          "try:\n    status = main(sys.argv[1:])\nexcept SystemExit as exc:\n"
          "    status = exc.code\n"
          "report = {'status': status, 'modules': sorted(sys.modules)}\n"
          "print(json.dumps(report), file=sys.stderr)\n")


def imported(*argv: str) -> tuple[int, set[str], str]:
    """Exit status, imported module names and stdout of ``dualtip ARGV`` in a fresh Python."""
    result = subprocess.run([sys.executable, "-c", REPORT, *argv], capture_output=True,
                            text=True, timeout=60, cwd=ROOT)
    report = json.loads(result.stderr.strip().splitlines()[-1])
    return report["status"], set(report["modules"]), result.stdout


def heavy(modules: set[str]) -> list[str]:
    return sorted(m for m in modules if any(m == h or m.startswith(f"{h}.") for h in HEAVY))


@pytest.mark.parametrize("argv", [("--help",), ("validate", "protocols/pick_place.yaml"),
                                  ("validate", "protocols/pyramid.yaml")],
                         ids=["help", "validate-pick-place", "validate-pyramid"])
def test_start_up_imports_no_plotting_and_no_fitting(argv):
    status, modules, _ = imported(*argv)
    assert status == 0
    assert heavy(modules) == []
    assert not [m for m in modules if m == "scipy" or m.startswith("scipy.")]


def test_drawing_a_figure_is_what_imports_matplotlib():
    _, modules, _ = imported("plot", "--help")
    assert "matplotlib" not in modules  # listing the figures draws none


def test_version_names_the_installed_distribution():
    from importlib.metadata import version

    status, _, out = imported("--version")
    assert (status, out.strip()) == (0, f"dualtip {version('dualtip')}")
