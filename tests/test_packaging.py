"""The build configuration maps this checkout's folders into the ``dualtip`` namespace:
every folder of Python modules under ``supervisor/`` and ``plugins/`` is a listed package,
the two top folders stay without ``__init__.py`` (tests/test_install.py shows why), and
every entry point names a module that imports."""

from __future__ import annotations

import importlib
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONFIG = tomllib.loads((ROOT / "pyproject.toml").read_text())
FOLDERS = CONFIG["tool"]["setuptools"]["package-dir"]


def test_package_dir_maps_the_two_folders_into_dualtip():
    assert FOLDERS == {"dualtip.supervisor": "supervisor", "dualtip.plugins": "plugins"}


def test_every_folder_of_modules_is_a_listed_package():
    found = set(FOLDERS)  # the roots of the mapping, modules of their own or not
    for package, folder in FOLDERS.items():
        for module in (ROOT / folder).rglob("*.py"):
            relative = module.parent.relative_to(ROOT / folder)
            found.add(".".join((package, *relative.parts)))
    assert sorted(CONFIG["tool"]["setuptools"]["packages"]) == sorted(found)


@pytest.mark.parametrize("folder", ["supervisor", "plugins"])
def test_top_folders_are_not_regular_packages(folder):
    assert not (ROOT / folder / "__init__.py").exists()


@pytest.mark.parametrize("name", sorted(CONFIG["project"]["entry-points"]["dualtip"]))
def test_every_entry_point_names_a_dualtip_module(name):
    module = CONFIG["project"]["entry-points"]["dualtip"][name]
    assert module.startswith("dualtip.plugins.")
    importlib.import_module(module)
