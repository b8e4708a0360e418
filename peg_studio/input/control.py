"""The one control model every input source produces, whatever the device.

A `ControlState` is what the person is asking for on one simulation tick;
a per-env controller (`peg_studio.input.controllers`) turns it into the env
action. A `ControlFrame` bundles that action with the raw device values the
session file keeps.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from peg_studio.errors import ConfigError

#: Virtual buttons: hotkeys reachable from the keyboard, a wheel or a script.
BUTTONS = ("record", "pause", "discard", "confirm", "back", "reset")

#: Grid moves named like the arrow keys; (row, col) deltas, y grows downward.
DIRECTIONS: Mapping[str, tuple[int, int]] = {
    "left": (0, -1),
    "down": (1, 0),
    "right": (0, 1),
    "up": (-1, 0),
}

FORWARD, REVERSE = 1, -1


def _clip(value: float, low: float, high: float) -> float:
    return min(high, max(low, float(value)))


@dataclass(frozen=True)
class ControlState:
    """What the person asks for on one tick.

    steering: -1 full left .. +1 full right (the car turns clockwise seen from
    above: the sign of `peg_studio.worlds.car.env`); throttle and brake: 0 released ..
    1 fully pressed; gear: +1 forward, -1 reverse. `buttons` are the virtual
    buttons pressed since the previous tick (edge-triggered: each press reaches
    exactly one tick). `clicked_cell` (row, col) and `direction` (a key of
    DIRECTIONS) are grid intents.
    """

    steering: float = 0.0
    throttle: float = 0.0
    brake: float = 0.0
    gear: int = FORWARD
    buttons: frozenset[str] = field(default_factory=frozenset)
    clicked_cell: tuple[int, int] | None = None
    direction: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "steering", _clip(self.steering, -1.0, 1.0))
        object.__setattr__(self, "throttle", _clip(self.throttle, 0.0, 1.0))
        object.__setattr__(self, "brake", _clip(self.brake, 0.0, 1.0))
        if self.gear not in (FORWARD, REVERSE):
            raise ConfigError(f"gear must be +1 (forward) or -1 (reverse), got {self.gear!r}")
        unknown = set(self.buttons) - set(BUTTONS)
        if unknown:
            raise ConfigError(
                f"unknown virtual button(s) {sorted(unknown)}; valid: {', '.join(BUTTONS)}"
            )
        object.__setattr__(self, "buttons", frozenset(self.buttons))
        if self.direction is not None and self.direction not in DIRECTIONS:
            raise ConfigError(
                f"unknown direction {self.direction!r}; valid: {', '.join(DIRECTIONS)}"
            )
        if self.clicked_cell is not None:
            row, col = self.clicked_cell
            object.__setattr__(self, "clicked_cell", (int(row), int(col)))

    def to_raw(self) -> dict[str, Any]:
        """JSON-serializable form for the session file's raw values."""
        raw: dict[str, Any] = {
            "steering": self.steering,
            "throttle": self.throttle,
            "brake": self.brake,
            "gear": self.gear,
        }
        if self.buttons:
            raw["buttons"] = sorted(self.buttons)
        if self.clicked_cell is not None:
            raw["clicked_cell"] = list(self.clicked_cell)
        if self.direction is not None:
            raw["direction"] = self.direction
        return raw


NEUTRAL = ControlState()


@dataclass(frozen=True)
class ControlFrame:
    """One tick of input: the env action, the control state and the raw device values.

    `action` is None when there is nothing to step this tick (a turn-based grid
    waiting for a click, a wheel that was unplugged); the caller then does not
    step the env. `raw` is JSON-serializable and goes into the session file.
    """

    action: Any
    control: ControlState
    raw: Mapping[str, Any]

    @property
    def buttons(self) -> frozenset[str]:
        return self.control.buttons

    @property
    def has_action(self) -> bool:
        return self.action is not None
