"""Installing dualtip beside Supervisord: nothing but ``dualtip.…`` is installed.

In a fresh virtual environment that already holds a distribution named ``supervisor`` (a
stand-in for Supervisord, built here with a ``supervisor/supervisord.py``), dualtip is
installed — editable from this checkout, and separately from a wheel built from it — and
then uninstalled. Supervisord's package must stay importable throughout, from any working
directory including this checkout's root (whose ``supervisor/`` and ``plugins/`` folders have
no ``__init__.py``, so a regular package found later on ``sys.path`` wins over them), and the
installed ``dualtip`` command must run a protocol.

Offline and fast: the environment sees the test interpreter's installed packages through a
``.pth`` file naming a folder of links to them (dualtip's own files left out, so pip in the
new environment never sees, or touches, the dualtip this suite runs from), and every install
is ``--no-deps --no-build-isolation --no-index`` with pip's configuration files ignored.
"""

from __future__ import annotations

import importlib.metadata
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
OFFLINE = ("--no-deps", "--no-build-isolation", "--no-index")
PROBE = "import supervisor.supervisord as s; print(s.__file__)"
OWN = ("dualtip", "__editable__", "supervisor", "__pycache__")
"""Entries of the test interpreter's site folders not linked into the new environment."""


class Venv:
    """A virtual environment in ``path`` whose ``python`` runs pip and dualtip."""

    def __init__(self, path: Path):
        subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(path)], check=True,
                       timeout=120)
        self.path = path
        self.bin = path / "bin"
        self.env = {"PATH": f"{self.bin}{os.pathsep}/usr/bin{os.pathsep}/bin",
                    "HOME": str(path), "PIP_CONFIG_FILE": os.devnull,
                    "PIP_DISABLE_PIP_VERSION_CHECK": "1", "PIP_NO_INPUT": "1"}
        self.purelib = Path(self.python(
            "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])",
            cwd=path).stdout.strip())

    def run(self, *args: str, cwd: Path, check: bool = True) -> subprocess.CompletedProcess:
        result = subprocess.run(args, cwd=cwd, env=self.env, capture_output=True, text=True,
                                timeout=180)
        if check:
            assert result.returncode == 0, f"{' '.join(args)}\n{result.stdout}\n{result.stderr}"
        return result

    def python(self, *args: str, cwd: Path, check: bool = True) -> subprocess.CompletedProcess:
        return self.run(str(self.bin / "python"), *args, cwd=cwd, check=check)

    def pip(self, *args: str, cwd: Path) -> subprocess.CompletedProcess:
        return self.python("-m", "pip", *args, cwd=cwd)


def _site_folders() -> set[Path]:
    """Where the test interpreter finds pip, setuptools and dualtip's dependencies."""
    names = ["pip", "setuptools"]
    names += [req.split(";")[0].split("[")[0].split(">")[0].split("=")[0].split("<")[0].strip()
              for req in importlib.metadata.requires("dualtip") or () if "extra ==" not in req]
    return {Path(importlib.metadata.distribution(name).locate_file("")).resolve()
            for name in names}


def _link_dependencies(folder: Path) -> None:
    folder.mkdir()
    for site in _site_folders():
        for entry in site.iterdir():
            if entry.name.startswith(OWN) or entry.suffix == ".pth":
                continue
            link = folder / entry.name
            if not link.exists():
                link.symlink_to(entry)


def _stand_in(folder: Path) -> Path:
    """A minimal distribution ``supervisor`` with the package layout of Supervisord."""
    package = folder / "supervisor"
    package.mkdir(parents=True)
    (package / "__init__.py").write_text("")
    (package / "supervisord.py").write_text('"""Stand-in for Supervisord."""\n')
    (folder / "pyproject.toml").write_text(textwrap.dedent("""\
        [build-system]
        requires = ["setuptools>=70.1"]
        build-backend = "setuptools.build_meta"

        [project]
        name = "supervisor"
        version = "4.2.5"

        [tool.setuptools]
        packages = ["supervisor"]
        """))
    return folder


@pytest.fixture
def venv(tmp_path) -> Venv:
    """A fresh environment holding only the stand-in ``supervisor`` distribution."""
    env = Venv(tmp_path / "venv")
    _link_dependencies(tmp_path / "deps")
    (env.purelib / "dependencies.pth").write_text(f"{tmp_path / 'deps'}\n")
    env.pip("install", *OFFLINE, str(_stand_in(tmp_path / "stand-in")), cwd=tmp_path)
    return env


def _checkout_copy(folder: Path) -> Path:
    """What a build of this checkout reads, copied so no stale ``build/`` leaks into a wheel."""
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", "build")
    for name in ("supervisor", "plugins"):
        shutil.copytree(ROOT / name, folder / name, ignore=ignore)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, folder / name)
    return folder


def _install(env: Venv, how: str, tmp_path: Path) -> None:
    if how == "editable":
        env.pip("install", *OFFLINE, "-e", str(ROOT), cwd=tmp_path)
        return
    source = _checkout_copy(tmp_path / "source")
    env.pip("wheel", *OFFLINE, "-w", str(tmp_path / "dist"), str(source), cwd=tmp_path)
    wheel, = (tmp_path / "dist").glob("dualtip-*.whl")
    env.pip("install", "--no-deps", "--no-index", str(wheel), cwd=tmp_path)


def _supervisord_is_the_stand_in(env: Venv, tmp_path: Path) -> None:
    for cwd in (tmp_path, ROOT):
        found = Path(env.python("-c", PROBE, cwd=cwd).stdout.strip())
        assert found == env.purelib / "supervisor" / "supervisord.py", f"from {cwd}"
        mixed = env.python("-c", "import supervisor.cli", cwd=cwd, check=False)
        assert "No module named 'supervisor.cli'" in mixed.stderr, f"from {cwd}"


@pytest.mark.parametrize("how", ["editable", "wheel"])
def test_dualtip_installs_and_uninstalls_beside_supervisord(venv, tmp_path, how):
    _install(venv, how, tmp_path)
    _supervisord_is_the_stand_in(venv, tmp_path)

    files = venv.pip("show", "-f", "dualtip", cwd=tmp_path).stdout.split("Files:", 1)[1]
    listed = [line.strip() for line in files.splitlines() if line.strip()]
    assert not [f for f in listed if f.startswith(("supervisor/", "plugins/"))], listed
    expected = ("dualtip/supervisor/run.py" if how == "wheel"
                else "__editable___dualtip_0_1_0_finder.py")
    assert expected in listed

    ran = venv.run(str(venv.bin / "dualtip"), "run", "protocols/pick_place.yaml", "--json",
                   cwd=ROOT)
    assert '"final_state": "done"' in ran.stdout.splitlines()[-1]
    where = venv.python("-c", "import dualtip.supervisor.run as r; print(r.__file__)",
                        cwd=tmp_path).stdout.strip()
    assert (Path(where).resolve() == ROOT / "supervisor" / "run.py") == (how == "editable")

    venv.pip("uninstall", "-y", "dualtip", cwd=tmp_path)
    _supervisord_is_the_stand_in(venv, tmp_path)
    for module in ("dualtip.supervisor.run", "dualtip.plugins.sim"):
        gone = venv.python("-c", f"import {module}", cwd=tmp_path, check=False)
        assert "ModuleNotFoundError: No module named 'dualtip" in gone.stderr, module
    # pip leaves the empty folders of namespace packages that hold no file of their own
    # (dualtip/, dualtip/plugins/ of a wheel install); no file of dualtip's stays
    assert not [p for p in (venv.purelib / "dualtip").rglob("*") if not p.is_dir()]
