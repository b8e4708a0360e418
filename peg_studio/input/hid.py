"""Wheels, pedals and gamepads: profiles, matching, per-GUID saved mappings, axis maths.

A `DeviceProfile` (assets/devices/*.toml, kind = "profile") says which axis
is steering, throttle and brake and what its raw values mean; it is matched
to a connected device by SDL GUID, USB vendor:product and name. A person's
own calibrated `DeviceMapping` is saved per GUID in the user config directory
and wins over the profile. `WheelReader` turns axis and button events into a
ControlState, with each axis treated as at rest until its first motion event
(SDL reports 0.0 before that, which would read as a half-pressed pedal).
"""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

from peg_studio.errors import ConfigError
from peg_studio.input.config_files import (
    check_keys,
    device_files,
    get_bool,
    get_int,
    get_number,
    get_str,
    load_toml,
    suggest,
)
from peg_studio.input.control import BUTTONS, FORWARD, REVERSE, ControlState
from peg_studio.paths import DEVICES_DIR, user_config_dir

#: Axis roles a profile may map; clutch is kept in the raw values only.
STEERING, THROTTLE, BRAKE, CLUTCH = "steering", "throttle", "brake", "clutch"
AXIS_ROLES = (STEERING, THROTTLE, BRAKE, CLUTCH)
#: What a wheel button can do: the virtual buttons plus gear selection.
BUTTON_ACTIONS = (*BUTTONS, "gear_forward", "gear_reverse", "gear_toggle")
MAPPING_FORMAT = 1


@dataclass(frozen=True)
class AxisMapping:
    """One axis: raw SDL values (-1..1) at the two ends of the control's range.

    Steering: `rest_end` is the raw value at full left lock, `active_end` at
    full right; the centre is their midpoint. Pedals: `rest_end` is the raw
    value released, `active_end` fully pressed; a pedal whose rest_end is
    above its active_end is "inverted" (G29: +1 released, -1 pressed).
    `deadzone` is a fraction of the full range ignored around the centre
    (steering) or at rest (pedals).
    """

    axis: int
    rest_end: float
    active_end: float
    deadzone: float = 0.0

    @property
    def inverted(self) -> bool:
        return self.rest_end > self.active_end

    def steering(self, raw: float) -> float:
        """-1 at left lock .. +1 at right lock, dead-zone around the centre rescaled away."""
        half = (self.active_end - self.rest_end) / 2.0
        if half == 0:
            return 0.0
        value = (raw - (self.rest_end + half)) / half
        magnitude = min(1.0, abs(value))
        if magnitude <= self.deadzone:
            return 0.0
        scaled = (magnitude - self.deadzone) / (1.0 - self.deadzone)
        return scaled if value > 0 else -scaled

    def pedal(self, raw: float) -> float:
        """0 released .. 1 fully pressed, dead-zone at rest rescaled away."""
        span = self.active_end - self.rest_end
        if span == 0:
            return 0.0
        value = min(1.0, max(0.0, (raw - self.rest_end) / span))
        if value <= self.deadzone:
            return 0.0
        return (value - self.deadzone) / (1.0 - self.deadzone)


@dataclass(frozen=True)
class DeviceMapping:
    """Axes and buttons of one device, from a profile or from the person's calibration."""

    source: str
    axes: Mapping[str, AxisMapping]
    buttons: Mapping[int, str] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {
            "source": self.source,
            "axes": {role: asdict(axis) for role, axis in self.axes.items()},
            "buttons": {str(button): action for button, action in self.buttons.items()},
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any], where: str) -> DeviceMapping:
        try:
            axes = {role: AxisMapping(**axis) for role, axis in data["axes"].items()}
            buttons = {int(b): str(a) for b, a in data.get("buttons", {}).items()}
            mapping = cls(str(data["source"]), MappingProxyType(axes), MappingProxyType(buttons))
        except (KeyError, TypeError, ValueError, AttributeError) as error:
            raise ConfigError(f"{where}: not a device mapping ({error}); calibrate again") from None
        _check_mapping(mapping, where)
        return mapping


def _check_mapping(mapping: DeviceMapping, where: str) -> None:
    for role in mapping.axes:
        if role not in AXIS_ROLES:
            raise ConfigError(f"{where}: unknown axis role {role!r}{suggest(role, AXIS_ROLES)}")
    for action in mapping.buttons.values():
        if action not in BUTTON_ACTIONS:
            raise ConfigError(
                f"{where}: unknown button action {action!r}{suggest(action, BUTTON_ACTIONS)}; "
                f"valid: {', '.join(BUTTON_ACTIONS)}"
            )


@dataclass(frozen=True)
class DeviceProfile:
    """A shipped description of a device family and how to recognise it."""

    name: str
    mapping: DeviceMapping
    guids: tuple[str, ...] = ()
    usb_ids: tuple[str, ...] = ()
    names: tuple[str, ...] = ()
    platforms: tuple[str, ...] = ()
    fallback: bool = False
    path: Path | None = None

    def match_score(self, guid: str, name: str, platform: str) -> int:
        """3 exact GUID, 2 USB vendor:product, 1 name, 0 fallback, -1 no match."""
        if self.platforms and not any(platform.startswith(p) for p in self.platforms):
            return -1
        if guid.lower() in self.guids:
            return 3
        usb = usb_id_from_guid(guid)
        if usb is not None and usb in self.usb_ids:
            return 2
        if any(part in name.lower() for part in self.names):
            return 1
        return 0 if self.fallback else -1


def usb_id_from_guid(guid: str) -> str | None:
    """ "vvvv:pppp" from an SDL2 joystick GUID (little-endian vendor and product), if it has one."""
    guid = guid.lower()
    if len(guid) != 32 or any(c not in "0123456789abcdef" for c in guid):
        return None
    if guid[12:16] != "0000" or guid[20:24] != "0000":
        return None  # not a vendor/product GUID (e.g. a name-hash GUID)
    vendor = guid[10:12] + guid[8:10]
    product = guid[18:20] + guid[16:18]
    return f"{vendor}:{product}"


_PROFILE_KEYS = (
    "kind",
    "name",
    "guids",
    "usb_ids",
    "names",
    "platforms",
    "fallback",
    "axes",
    "buttons",
)


def _string_list(data: Mapping[str, Any], key: str, where: str) -> tuple[str, ...]:
    value = data.get(key, [])
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ConfigError(f"{where}: {key} must be a list of strings")
    return tuple(v.lower() for v in value)


def parse_axis(role: str, table: Mapping[str, Any], where: str) -> AxisMapping:
    where = f"{where} [axes.{role}]"
    if role == STEERING:
        check_keys(table, ("axis", "left", "right", "deadzone"), where)
        rest, active = (
            get_number(table, "left", -1.0, where),
            get_number(table, "right", 1.0, where),
        )
    else:
        check_keys(table, ("axis", "released", "pressed", "deadzone"), where)
        rest = get_number(table, "released", 1.0, where)
        active = get_number(table, "pressed", -1.0, where)
    axis = get_int(table, "axis", None, where)
    if axis is None or axis < 0:
        raise ConfigError(f"{where}: axis (a non-negative axis index) is required")
    if rest == active:
        raise ConfigError(f"{where}: the two ends of the axis are equal ({rest})")
    deadzone = get_number(table, "deadzone", 0.0, where, low=0.0, high=0.5)
    return AxisMapping(axis, rest, active, deadzone)


def parse_profile(data: Mapping[str, Any], where: str) -> DeviceProfile:
    check_keys(data, _PROFILE_KEYS, where)
    if data.get("kind") != "profile":
        raise ConfigError(f'{where}: kind must be "profile", got {data.get("kind")!r}')
    name = get_str(data, "name", None, where)
    if not name:
        raise ConfigError(f"{where}: name is required")
    axes_table = data.get("axes", {})
    check_keys(axes_table, AXIS_ROLES, f"{where} [axes]")
    axes = {role: parse_axis(role, table, where) for role, table in axes_table.items()}
    if STEERING not in axes and THROTTLE not in axes:
        raise ConfigError(f"{where}: map at least [axes.steering] or [axes.throttle]")
    buttons_table = data.get("buttons", {})
    check_keys(buttons_table, BUTTON_ACTIONS, f"{where} [buttons]")
    buttons: dict[int, str] = {}
    for action, indices in buttons_table.items():
        for index in indices if isinstance(indices, list) else [indices]:
            if isinstance(index, bool) or not isinstance(index, int) or index < 0:
                raise ConfigError(f"{where}: button {action} must be button indices, got {index!r}")
            buttons[index] = action
    mapping = DeviceMapping(f"profile:{name}", MappingProxyType(axes), MappingProxyType(buttons))
    return DeviceProfile(
        name=name,
        mapping=mapping,
        guids=_string_list(data, "guids", where),
        usb_ids=_string_list(data, "usb_ids", where),
        names=_string_list(data, "names", where),
        platforms=_string_list(data, "platforms", where),
        fallback=get_bool(data, "fallback", False, where),
    )


def load_profile(path: Path | str) -> DeviceProfile:
    path = Path(path)
    return replace(parse_profile(load_toml(path), str(path)), path=path)


def load_profiles(directory: Path | str = DEVICES_DIR) -> list[DeviceProfile]:
    """Every `kind = "profile"` file in `directory`, in file-name order."""
    return [load_profile(path) for path in device_files("profile", Path(directory))]


def match_profile(
    guid: str, name: str, profiles: Sequence[DeviceProfile], platform: str = sys.platform
) -> DeviceProfile:
    """The best profile for a device: GUID, then USB id, then name, then the fallback."""
    scored = [(p.match_score(guid, name, platform), i, p) for i, p in enumerate(profiles)]
    scored = [entry for entry in scored if entry[0] >= 0]
    if not scored:
        raise ConfigError(
            f"no device profile matches {name!r} ({guid}) and none is marked fallback = true; "
            f"add one to {DEVICES_DIR}"
        )
    return max(scored, key=lambda entry: (entry[0], -entry[1]))[2]


def calibration_path(guid: str, config_dir: Path | None = None) -> Path:
    safe = "".join(c for c in guid.lower() if c.isalnum()) or "unknown"
    return (config_dir or user_config_dir()) / "devices" / f"{safe}.json"


def save_calibration(
    guid: str, name: str, mapping: DeviceMapping, config_dir: Path | None = None
) -> Path:
    """Write the person's mapping for this GUID atomically (a crash never leaves half a file)."""
    path = calibration_path(guid, config_dir)
    path.parent.mkdir(parents=True, exist_ok=True)
    document = {"format": MAPPING_FORMAT, "guid": guid, "name": name, **mapping.to_json()}
    temporary = path.with_suffix(".json.tmp")
    temporary.write_text(json.dumps(document, indent=2) + "\n", encoding="utf-8")
    os.replace(temporary, path)
    return path


def load_calibration(guid: str, config_dir: Path | None = None) -> DeviceMapping | None:
    """The saved mapping for this GUID, or None when the device was never calibrated."""
    path = calibration_path(guid, config_dir)
    if not path.exists():
        return None
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as error:
        raise ConfigError(f"{path}: unreadable calibration ({error}); calibrate again") from None
    if not isinstance(document, dict) or document.get("format") != MAPPING_FORMAT:
        raise ConfigError(f"{path}: unknown calibration format; calibrate again")
    return DeviceMapping.from_json(document, str(path))


def mapping_for(
    guid: str,
    name: str,
    profiles: Iterable[DeviceProfile] | None = None,
    *,
    config_dir: Path | None = None,
    platform: str = sys.platform,
) -> DeviceMapping:
    """The person's saved mapping for this GUID, else the best-matching profile's."""
    saved = load_calibration(guid, config_dir)
    if saved is not None:
        return saved
    profiles = list(profiles) if profiles is not None else load_profiles()
    return match_profile(guid, name, profiles, platform).mapping


class WheelReader:
    """Axis and button events of one device -> ControlState, per the device's mapping."""

    def __init__(self, mapping: DeviceMapping) -> None:
        self.mapping = mapping
        self.axis_values: dict[int, float] = {}
        self.gear = FORWARD
        self._pending: set[str] = set()

    def forget_axes(self) -> None:
        """A re-plugged device reports 0.0 again until each axis moves: start over."""
        self.axis_values.clear()

    def handle_axis(self, axis: int, value: float) -> None:
        self.axis_values[axis] = float(value)

    def handle_button(self, button: int, pressed: bool) -> None:
        action = self.mapping.buttons.get(button)
        if not pressed or action is None:
            return
        if action == "gear_forward":
            self.gear = FORWARD
        elif action == "gear_reverse":
            self.gear = REVERSE
        elif action == "gear_toggle":
            self.gear = -self.gear
        else:
            self._pending.add(action)

    def value(self, role: str) -> float:
        """The control value of one role: 0 until that axis has moved (the first-motion rule)."""
        axis = self.mapping.axes.get(role)
        if axis is None or axis.axis not in self.axis_values:
            return 0.0
        raw = self.axis_values[axis.axis]
        return axis.steering(raw) if role == STEERING else axis.pedal(raw)

    def controls(self) -> ControlState:
        """This tick's ControlState; consumes the buttons pressed since the last tick."""
        buttons = frozenset(self._pending)
        self._pending.clear()
        return ControlState(
            steering=self.value(STEERING),
            throttle=self.value(THROTTLE),
            brake=self.value(BRAKE),
            gear=self.gear,
            buttons=buttons,
        )

    def raw(self) -> dict[str, Any]:
        """Raw axis values seen so far (JSON-serializable) for the session file."""
        raw: dict[str, Any] = {"axes": {str(a): v for a, v in sorted(self.axis_values.items())}}
        if CLUTCH in self.mapping.axes:
            raw["clutch"] = self.value(CLUTCH)
        return raw
