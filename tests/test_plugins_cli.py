"""``dualtip plugins`` and third-party plugins: the example package ``examples/damped_x``
(a coupling and a detector) found through its entry point or loaded with ``--plugin``, and
used from a protocol."""

import json
import math
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from dualtip.supervisor.cli.main import main
from dualtip.supervisor.records.hdf5 import load
from dualtip.supervisor.tick.signals import Signals

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "damped_x"
PROTOCOL = EXAMPLE / "protocol.yaml"
CODE = "import sys; from dualtip.supervisor.cli.main import main; sys.exit(main(sys.argv[1:]))"


def listed(capsys, *args: str) -> list[dict]:
    assert main(["plugins", "--json", *args]) == 0
    return json.loads(capsys.readouterr().out)


def row(rows: list[dict], kind: str, name: str) -> dict:
    return next(r for r in rows if r["kind"] == kind and r["name"] == name)


def test_builtins_are_listed_with_their_entry_points(capsys):
    rows = listed(capsys)
    assert row(rows, "couplings", "null")["plugin"] == "couplings"
    sim = row(rows, "rig_adapters", "sim")
    assert (sim["module"], sim["distribution"].split()[0]) == ("dualtip.plugins.sim", "dualtip")


def test_table_has_a_header_and_one_line_per_name(capsys):
    assert main(["plugins"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["kind", "name", "plugin", "module", "distribution", "extra",
                                "library"]
    assert any(line.split()[:2] == ["couplings", "null"] for line in lines[1:])


def test_plugin_module_given_by_option_is_loaded(capsys, monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLE))
    viscous = row(listed(capsys, "--plugin", "dualtip_damped_x"), "couplings", "viscous")
    assert viscous == {"kind": "couplings", "name": "viscous", "plugin": "dualtip_damped_x",
                       "module": "dualtip_damped_x", "distribution": "--plugin",
                       "extra": "", "library": ""}


def test_unknown_plugin_module_is_a_clear_error(capsys):
    assert main(["plugins", "--plugin", "no_such_plugin_module"]) == 2
    assert "cannot load plugin module 'no_such_plugin_module'" in capsys.readouterr().err


def test_unknown_coupling_lists_the_available_ones(capsys, monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLE))
    assert main(["validate", str(PROTOCOL)]) == 2
    err = capsys.readouterr().err
    assert f"{PROTOCOL}:" in err and "tasks.0.couplings.coarse.lowerI.z" in err
    assert "unknown coupling 'viscous'; available: " in err
    assert "null" in err.split("available: ", 1)[1]
    assert "tasks.0.detectors.pickplace.F.0: unknown detector 'auto_release'; available: " in err
    assert main(["validate", str(PROTOCOL), "--plugin", "dualtip_damped_x"]) == 0


@pytest.fixture
def installed(tmp_path) -> Path:
    """The example as pip would install it: its package and a ``.dist-info`` whose
    ``entry_points.txt`` is generated from the example's own ``pyproject.toml``."""
    project = tomllib.loads((EXAMPLE / "pyproject.toml").read_text())["project"]
    dist = tmp_path / f"{project['name'].replace('-', '_')}-{project['version']}.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text(
        f"Metadata-Version: 2.1\nName: {project['name']}\nVersion: {project['version']}\n")
    lines = [f"{name} = {value}" for name, value in project["entry-points"]["dualtip"].items()]
    (dist / "entry_points.txt").write_text("[dualtip]\n" + "\n".join(lines) + "\n")
    return tmp_path


def cli(*args: str, path: list[Path], commands: str = "") -> subprocess.CompletedProcess:
    pythonpath = ":".join(str(p) for p in (ROOT, *path))
    return subprocess.run([sys.executable, "-c", CODE, *args], input=commands, cwd=ROOT,
                          capture_output=True, text=True, timeout=120,
                          env={"PYTHONPATH": pythonpath, "PATH": "/usr/bin:/bin"})


def test_installed_example_is_found_through_its_entry_point(installed):
    result = cli("plugins", "--json", path=[installed, EXAMPLE])
    rows = json.loads(result.stdout)
    for kind, name in (("couplings", "viscous"), ("detectors", "auto_release")):
        found = row(rows, kind, name)
        assert (found["plugin"], found["distribution"]) == ("damped_x", "dualtip-damped-x 0.1.0")


def test_protocol_uses_the_plugin_coupling_in_its_phase(installed):
    result = cli("step", str(PROTOCOL), path=[installed, EXAMPLE],
                 commands="next\n" * 5 + "quit\n")
    lowering = result.stdout.split("== task1.coarse.lowerI ")[1].split("step>")[0]
    assert "couplings  z: Viscous(axis='z'" in lowering
    assert "detectors: surface · automation: lower" in lowering
    assert result.returncode == 1, result.stderr


def test_protocol_runs_with_the_plugins_coupling_and_its_detector(installed, tmp_path):
    """The whole protocol: ``viscous`` is Tip I's z coupling while the tip is lowered, and
    ``auto_release`` takes the release itself, a hold after the vertical stop — sooner than
    the operator reacts, and with no operator command."""
    recording = tmp_path / "run.h5"
    result = cli("run", str(PROTOCOL), "--json", "--record", str(recording),
                 path=[installed, EXAMPLE])
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout.splitlines()[-1])["final_state"] == "done"
    run = load(recording)
    states, couplings = run.ticks["state"], run.ticks["couplings"]
    assert set(couplings[states == "task1.coarse.lowerI"]) == {
        "z:Viscous(axis='z', damping=50000 N·s/m, tau=0.02 s)"}
    placed = next(e["t_s"] for e in run.events if e["dest"] == "task1.pickplace.F")
    released = next(e for e in run.events if e["source"] == "task1.pickplace.F")
    assert (released["event"], released["dest"]) == ("confirm", "task1.release.apartII")
    # HOLD after F_ao stops moving: the sphere settles for < 0.1 s after the vertical stop
    assert 0.1 <= released["t_s"] - placed < 0.1 + 0.1
    assert not [e for e in run.events if e["source"] == "operator"
                and placed <= e["t_s"] <= released["t_s"]]


@pytest.mark.parametrize(("forces_nN", "fires_at"), [
    ([125.0] * 150, 100),
    ([92.0, 109.0, 118.0, *[125.0] * 150], 103),
    ([125.0] * 60 + [140.0] + [125.0] * 150, 161),
], ids=["steady", "settling", "a-jump-restarts-the-wait"])
def test_auto_release_confirms_after_the_force_has_held(monkeypatch, forces_nN, fires_at):
    monkeypatch.syspath_prepend(str(EXAMPLE))
    from types import SimpleNamespace

    from dualtip_damped_x.release import auto_release

    check = auto_release(None, SimpleNamespace(dt=1e-3))
    signals = Signals()
    fired = []
    for force in forces_nN:
        signals.force = force * 1e-9
        fired.append(check(None, signals))
    assert fired.index("confirm") == fires_at
    assert set(fired[:fires_at]) == {None}


def test_viscous_coupling_opposes_the_tip_motion(monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLE))
    from dualtip_damped_x.viscous import Viscous

    coupling = Viscous(None, "z")
    signals = Signals()
    forces = []
    for tick in range(200):
        signals.tip_z = -2e-6 * tick * 1e-3  # lowering at 2 µm/s
        forces.append(coupling(signals, 1e-3))
    assert forces[0] == 0.0
    assert forces[-1] == pytest.approx(0.1, rel=1e-3)  # c·v = 5e4 N·s/m × 2 µm/s, upwards
    coupling.reset()
    assert coupling(signals, 1e-3) == 0.0 and not math.isnan(forces[-1])

