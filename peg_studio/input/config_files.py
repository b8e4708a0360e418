"""Strict TOML reading for device files: unknown names are errors that suggest the right one."""

from __future__ import annotations

import difflib
import tomllib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from peg_studio.errors import ConfigError


def suggest(name: str, valid: Iterable[str], limit: int = 3) -> str:
    """' (did you mean "x"?)' for the nearest valid names, or '' when none is close."""
    close = difflib.get_close_matches(name, list(valid), n=limit, cutoff=0.5)
    if not close:
        return ""
    return " (did you mean " + " or ".join(f'"{c}"' for c in close) + "?)"


def load_toml(path: Path | str) -> dict[str, Any]:
    """Read a TOML file; a missing or malformed file is a ConfigError naming it."""
    path = Path(path)
    try:
        with path.open("rb") as handle:
            return tomllib.load(handle)
    except FileNotFoundError:
        raise ConfigError(f"{path}: file not found") from None
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path}: not valid TOML: {error}") from None


def check_keys(table: Mapping[str, Any], valid: Iterable[str], where: str) -> None:
    """Reject keys of `table` outside `valid`, naming the nearest valid key."""
    valid = list(valid)
    for key in table:
        if key not in valid:
            raise ConfigError(
                f"{where}: unknown key {key!r}{suggest(key, valid)}; valid keys: {', '.join(valid)}"
            )


def get_number(
    table: Mapping[str, Any],
    key: str,
    default: float,
    where: str,
    *,
    low: float | None = None,
    high: float | None = None,
) -> float:
    """A number from `table` (ints accepted), checked against an optional range."""
    value = table.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{where}: {key} must be a number, got {value!r}")
    if (low is not None and value < low) or (high is not None and value > high):
        raise ConfigError(f"{where}: {key} = {value} is outside [{low}, {high}]")
    return float(value)


def get_int(table: Mapping[str, Any], key: str, default: int | None, where: str) -> int | None:
    value = table.get(key, default)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{where}: {key} must be an integer, got {value!r}")
    return value


def get_bool(table: Mapping[str, Any], key: str, default: bool, where: str) -> bool:
    value = table.get(key, default)
    if not isinstance(value, bool):
        raise ConfigError(f"{where}: {key} must be true or false, got {value!r}")
    return value


def get_str(table: Mapping[str, Any], key: str, default: str | None, where: str) -> str | None:
    value = table.get(key, default)
    if value is not None and not isinstance(value, str):
        raise ConfigError(f"{where}: {key} must be a string, got {value!r}")
    return value


def device_files(kind: str, directory: Path | None = None) -> list[Path]:
    """The device files of one kind ("profile", "keymap", "can") in the bundled devices, by name.

    Files that do not parse are left out here; loading one reports its error.
    """
    from peg_studio.paths import DEVICES_DIR

    found = []
    for path in sorted((directory or DEVICES_DIR).glob("*.toml")):
        try:
            data = load_toml(path)
        except ConfigError:
            continue
        if data.get("kind") == kind:
            found.append(path)
    return found
