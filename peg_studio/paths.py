"""Where PeG Studio's bundled files and the user's files live."""

from __future__ import annotations

import os
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
REPO_ROOT = PACKAGE_DIR.parent
# A wheel carries the repository's assets/ inside the package (pyproject's package-dir);
# a source tree, and so the editable install, has them beside it.
_WHEEL_ASSETS = PACKAGE_DIR / "assets"
INSTALLED = _WHEEL_ASSETS.is_dir()
ASSETS_DIR = _WHEEL_ASSETS if INSTALLED else REPO_ROOT / "assets"
TASKS_DIR = ASSETS_DIR / "tasks"
DEVICES_DIR = ASSETS_DIR / "devices"
EXAMPLES_DIR = ASSETS_DIR / "examples"


def _default_sessions_dir() -> Path:
    """The repository's sessions/ in a source tree; the user's data folder in an installed copy."""
    if not INSTALLED:
        return REPO_ROOT / "sessions"
    base = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(base) / "peg-studio" / "sessions"


DEFAULT_SESSIONS_DIR = _default_sessions_dir()


def user_config_dir() -> Path:
    """Per-user settings (calibrated wheel mappings, ...): $PEG_STUDIO_CONFIG or XDG config."""
    override = os.environ.get("PEG_STUDIO_CONFIG")
    if override:
        return Path(override)
    base = os.environ.get("XDG_CONFIG_HOME") or str(Path.home() / ".config")
    return Path(base) / "peg-studio"


def user_log_dir() -> Path:
    """Where the studio writes its log file (details of errors shown to the user)."""
    override = os.environ.get("PEG_STUDIO_LOGS")
    if override:
        return Path(override)
    base = os.environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return Path(base) / "peg-studio"
