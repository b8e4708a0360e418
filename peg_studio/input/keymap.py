"""Rebindable key map: actions bound to key *names* (pygame's names) in a TOML file.

Names, not key codes, so a file reads like `throttle = ["up", "w"]` and
survives SDL versions. An unknown key or action name is a ConfigError that
suggests the nearest valid ones.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

from peg_studio.errors import ConfigError
from peg_studio.input.config_files import check_keys, get_number, get_str, load_toml, suggest
from peg_studio.input.control import BUTTONS
from peg_studio.paths import DEVICES_DIR

DEFAULT_KEYMAP_PATH = DEVICES_DIR / "keyboard.toml"

_LETTERS = tuple("abcdefghijklmnopqrstuvwxyz")
_DIGITS = tuple("0123456789")
_KEYPAD = tuple(f"[{c}]" for c in (*_DIGITS, "+", "-", "*", "/", "."))
_FUNCTION = tuple(f"f{n}" for n in range(1, 16))
_NAMED = (
    "left", "right", "up", "down", "space", "return", "enter", "escape", "tab", "backspace",
    "delete", "insert", "home", "end", "page up", "page down", "caps lock", "numlock",
    "scroll lock", "print screen", "break", "menu", "help", "clear",
    "left shift", "right shift", "left ctrl", "right ctrl", "left alt", "right alt",
    "left meta", "right meta", "alt gr",
)  # fmt: skip
_PUNCTUATION = tuple("-=[]\\;',./`")

#: Every key name a key map may use: pygame's `key.name()` spelling (tested against pygame).
KEY_NAMES = frozenset(_LETTERS + _DIGITS + _KEYPAD + _FUNCTION + _NAMED + _PUNCTUATION)

#: Held actions drive the car's axes; the others fire once per press.
HELD_ACTIONS = ("steer_left", "steer_right", "throttle", "brake")
PRESS_ACTIONS = ("gear_toggle", "move_left", "move_down", "move_right", "move_up", *BUTTONS)
ACTIONS = HELD_ACTIONS + PRESS_ACTIONS


@dataclass(frozen=True)
class Ramp:
    """How fast keyboard driving moves each axis, in full scale per second of sim time."""

    steer_per_s: float = 2.5
    steer_return_per_s: float = 4.0
    throttle_per_s: float = 1.5
    throttle_release_per_s: float = 3.0
    brake_per_s: float = 3.0
    brake_release_per_s: float = 4.0


@dataclass(frozen=True)
class KeyMap:
    """Actions bound to key names; `actions_for(key)` answers the adapter's question."""

    name: str
    bindings: Mapping[str, tuple[str, ...]]
    ramp: Ramp = Ramp()
    path: Path | None = None

    def actions_for(self, key: str) -> tuple[str, ...]:
        return tuple(action for action, keys in self.bindings.items() if key in keys)

    def keys_for(self, action: str) -> tuple[str, ...]:
        return self.bindings.get(action, ())


def parse_keymap(data: Mapping[str, object], where: str = "key map") -> KeyMap:
    """Build a KeyMap from a TOML table; see assets/devices/keyboard.toml."""
    check_keys(data, ("kind", "name", "keys", "ramp"), where)
    if data.get("kind", "keymap") != "keymap":
        raise ConfigError(f'{where}: kind must be "keymap", got {data.get("kind")!r}')
    keys = data.get("keys", {})
    if not isinstance(keys, dict):
        raise ConfigError(f"{where}: [keys] must be a table of action = [key names]")
    bindings: dict[str, tuple[str, ...]] = {}
    for action, names in keys.items():
        if action not in ACTIONS:
            raise ConfigError(
                f"{where}: unknown action {action!r}{suggest(action, ACTIONS)}; "
                f"valid actions: {', '.join(ACTIONS)}"
            )
        if isinstance(names, str):
            names = [names]
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise ConfigError(f"{where}: {action} must be a key name or a list of key names")
        for key in names:
            if key not in KEY_NAMES:
                raise ConfigError(
                    f"{where}: unknown key name {key!r} for {action}"
                    f"{suggest(key.lower(), KEY_NAMES)}; key names are pygame's, e.g. "
                    '"left", "space", "left shift", "a", "f5"'
                )
        bindings[action] = tuple(names)
    ramp_table = data.get("ramp", {})
    if not isinstance(ramp_table, dict):
        raise ConfigError(f"{where}: [ramp] must be a table")
    fields = Ramp.__dataclass_fields__
    check_keys(ramp_table, fields, f"{where} [ramp]")
    ramp = Ramp(
        **{
            key: get_number(ramp_table, key, fields[key].default, where, low=0.01, high=1000)
            for key in ramp_table
        }
    )
    name = get_str(data, "name", "keyboard", where) or "keyboard"
    return KeyMap(name=name, bindings=MappingProxyType(bindings), ramp=ramp)


def load_keymap(path: Path | str | None = None) -> KeyMap:
    """Load a key map file (default: assets/devices/keyboard.toml)."""
    path = Path(path) if path is not None else DEFAULT_KEYMAP_PATH
    keymap = parse_keymap(load_toml(path), where=str(path))
    return KeyMap(keymap.name, keymap.bindings, keymap.ramp, path)
