"""A plain (non-editable) install ships every bundled asset: tasks, devices, examples, UI theme.

The files a wheel gets are selected by pyproject's [tool.setuptools.package-data] globs minus
[tool.setuptools.exclude-package-data]; this test applies them the way setuptools' build_py does
(glob with recursive=True from the package folder, then fnmatch on the joined path), so it needs
neither a build nor the network.
"""

from __future__ import annotations

import fnmatch
import glob
import os
import tomllib
from pathlib import Path

import peg_studio
from peg_studio.paths import ASSETS_DIR, DEVICES_DIR, EXAMPLES_DIR, TASKS_DIR

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = Path(peg_studio.__file__).resolve().parent
CACHE_SUFFIXES = {".pegc"}  # score caches, rebuilt on demand and git-ignored: not shipped


def _setuptools_config() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"][
        "setuptools"
    ]


def _shipped_files() -> set[Path]:
    config = _setuptools_config()
    include = config["package-data"]["peg_studio"]
    exclude = config.get("exclude-package-data", {}).get("peg_studio", [])
    src = str(PACKAGE)
    files = {
        Path(name)
        for pattern in include
        for name in glob.glob(os.path.join(src, pattern), recursive=True)
        if Path(name).is_file()
    }
    return {
        path
        for path in files
        if not any(fnmatch.fnmatch(str(path), os.path.join(src, pattern)) for pattern in exclude)
    }


def test_assets_live_inside_the_package():
    assert ASSETS_DIR.parent == PACKAGE
    for folder in (TASKS_DIR, DEVICES_DIR, EXAMPLES_DIR):
        assert folder.parent == ASSETS_DIR and folder.is_dir()


def test_package_data_ships_every_asset_file():
    assets = {
        path
        for path in ASSETS_DIR.rglob("*")
        if path.is_file() and path.suffix not in CACHE_SUFFIXES and "__pycache__" not in path.parts
    }
    assert {path.relative_to(ASSETS_DIR).parts[0] for path in assets} >= {
        "tasks",
        "devices",
        "examples",
        "ui",
    }
    missing = sorted(str(path.relative_to(PACKAGE)) for path in assets - _shipped_files())
    assert not missing, f"pyproject package-data leaves out {missing}"


def test_score_caches_are_not_shipped():
    assert not [path for path in _shipped_files() if path.suffix in CACHE_SUFFIXES]
