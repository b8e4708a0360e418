"""A plain (non-editable) install ships every bundled asset: tasks, devices, examples, UI theme.

The repository keeps them in the top-level assets/ (docs/architecture.md); pyproject maps it
to the package `peg_studio.assets`. The files a wheel gets are selected by the package-data
globs minus exclude-package-data; this test applies them the way setuptools' build_py does
(glob with recursive=True from the package's folder, then fnmatch on the joined path), so it
needs neither a build nor the network.
"""

from __future__ import annotations

import fnmatch
import glob
import os
import tomllib
from pathlib import Path

from peg_studio import paths
from peg_studio.paths import ASSETS_DIR, DEVICES_DIR, EXAMPLES_DIR, TASKS_DIR

ROOT = Path(__file__).resolve().parents[1]
CACHE_SUFFIXES = {".pegc"}  # score caches, rebuilt on demand and git-ignored: not shipped


def _setuptools_config() -> dict:
    document = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    return document["tool"]["setuptools"]


def _shipped_assets() -> set[Path]:
    config = _setuptools_config()
    source = str(ROOT / config["package-dir"]["peg_studio.assets"])
    include = config["package-data"]["peg_studio.assets"]
    exclude = config.get("exclude-package-data", {}).get("peg_studio.assets", [])
    files = {
        Path(name)
        for pattern in include
        for name in glob.glob(os.path.join(source, pattern), recursive=True)
        if Path(name).is_file()
    }
    return {
        path
        for path in files
        if not any(fnmatch.fnmatch(str(path), os.path.join(source, p)) for p in exclude)
    }


def test_the_source_tree_keeps_assets_beside_the_package():
    assert ASSETS_DIR.resolve() == (ROOT / "assets").resolve()
    for folder in (TASKS_DIR, DEVICES_DIR, EXAMPLES_DIR):
        assert folder.parent == ASSETS_DIR and folder.is_dir()


def test_every_package_folder_is_listed_for_the_wheel():
    folders = {
        ".".join(init.parent.relative_to(ROOT).parts)
        for init in (ROOT / "peg_studio").rglob("__init__.py")
    }
    assert set(_setuptools_config()["packages"]) == folders | {"peg_studio.assets"}


def test_package_data_ships_every_asset_file():
    assets = {
        path
        for path in (ROOT / "assets").rglob("*")
        if path.is_file() and path.suffix not in CACHE_SUFFIXES and "__pycache__" not in path.parts
    }
    top = {path.relative_to(ROOT / "assets").parts[0] for path in assets}
    assert top >= {"tasks", "devices", "examples", "ui"}
    missing = sorted(str(path.relative_to(ROOT)) for path in assets - _shipped_assets())
    assert not missing, f"pyproject package-data leaves out {missing}"


def test_score_caches_are_not_shipped():
    caches = list((ROOT / "assets").rglob("*.pegc"))
    assert not [path for path in _shipped_assets() if path.suffix in CACHE_SUFFIXES]
    assert not set(caches) & _shipped_assets()


def test_an_installed_copy_records_into_the_users_data_folder(monkeypatch, tmp_path):
    monkeypatch.setattr(paths, "INSTALLED", True)
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path))
    assert paths._default_sessions_dir() == tmp_path / "peg-studio" / "sessions"
    monkeypatch.setattr(paths, "INSTALLED", False)
    assert paths._default_sessions_dir() == ROOT / "sessions"
