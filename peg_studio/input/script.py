"""`script:FILE`: a JSON list of timed control states (car) or grid clicks, as an input source.

Car script entries: `{"t": seconds, "steering": .. (+1 full right), "throttle": .., "brake": ..,
"gear": 1 | -1, "buttons": [..], "stop": true}`; each field holds from its
entry's sim time until an entry changes it; buttons fire on one tick. The
script finishes at an entry with `"stop": true`, or else one tick after its
last entry took effect. Grid script entries: `{"click": [row, col]}` or
`{"move": "left" | "down" | "right" | "up"}` (optionally with "buttons"),
one step per entry; a click that is not a neighbour (after a slip) is
skipped with a warning. Buttons act on the take as the studio's keys do
("pause" toggles, "confirm" stops and saves, "discard" discards; see
`peg_studio.recording`).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from peg_studio.errors import ConfigError
from peg_studio.input.base import InputSource
from peg_studio.input.config_files import check_keys, suggest
from peg_studio.input.control import BUTTONS, DIRECTIONS, ControlFrame, ControlState
from peg_studio.input.controllers import Controller
from peg_studio.untrusted import load_json_file

CAR_KEYS = ("t", "steering", "throttle", "brake", "gear", "buttons", "stop")
GRID_KEYS = ("click", "move", "buttons")
_TIME_EPS = 1e-9


def _entry_error(where: str, index: int, message: str) -> ConfigError:
    return ConfigError(f"{where}: entry {index}: {message}")


def _check_entry(entry: Any, index: int, timed: bool, where: str) -> dict[str, Any]:
    if not isinstance(entry, dict):
        raise _entry_error(where, index, f"must be an object, got {entry!r}")
    check_keys(entry, CAR_KEYS if timed else GRID_KEYS, f"{where}: entry {index}")
    buttons = entry.get("buttons", [])
    if not isinstance(buttons, list) or any(b not in BUTTONS for b in buttons):
        bad = [b for b in buttons if b not in BUTTONS] if isinstance(buttons, list) else buttons
        raise _entry_error(where, index, f"unknown button(s) {bad!r}; valid: {', '.join(BUTTONS)}")
    if timed:
        t = entry.get("t")
        if isinstance(t, bool) or not isinstance(t, int | float) or t < 0:
            raise _entry_error(
                where, index, f"t (seconds of sim time, >= 0) is required, got {t!r}"
            )
        for key in ("steering", "throttle", "brake"):
            value = entry.get(key, 0.0)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise _entry_error(where, index, f"{key} must be a number, got {value!r}")
        if entry.get("gear", 1) not in (1, -1):
            raise _entry_error(where, index, f"gear must be 1 or -1, got {entry['gear']!r}")
        return entry
    if ("click" in entry and "move" in entry) or not ({"click", "move"} & set(entry) or buttons):
        raise _entry_error(where, index, 'give exactly one of "click": [row, col] or "move"')
    if "click" in entry:
        click = entry["click"]
        if (
            not isinstance(click, list)
            or len(click) != 2
            or not all(isinstance(v, int) and not isinstance(v, bool) for v in click)
        ):
            raise _entry_error(where, index, f"click must be [row, col] integers, got {click!r}")
    if "move" in entry and entry["move"] not in DIRECTIONS:
        move = str(entry["move"])
        raise _entry_error(
            where,
            index,
            f"unknown move {move!r}{suggest(move, DIRECTIONS)}; valid: {', '.join(DIRECTIONS)}",
        )
    return entry


def load_script(path: Path | str, timed: bool) -> list[dict[str, Any]]:
    """Read and validate a script: timed control values for a driven controller, else moves."""
    path = Path(path)
    entries = load_json_file(path, "script", ConfigError)
    if not isinstance(entries, list) or not entries:
        raise ConfigError(f"{path}: a script is a non-empty JSON list of entries")
    entries = [_check_entry(e, i, timed, str(path)) for i, e in enumerate(entries)]
    if timed:
        times = [float(e["t"]) for e in entries]
        if any(b < a for a, b in itertools.pairwise(times)):
            raise ConfigError(f"{path}: entry times must not decrease")
        if any(e.get("stop") for e in entries[:-1]):
            raise ConfigError(f'{path}: only the last entry may have "stop": true')
    return entries


class ScriptSource(InputSource):
    """Plays a script, one ControlFrame per tick; None once it has finished."""

    def __init__(
        self,
        path: Path | str,
        controller: Controller,
        tick_seconds: float | None,
        entries: Sequence[Mapping[str, Any]] | None = None,
    ) -> None:
        super().__init__(f"script:{Path(path).name}", controller)
        self.path = Path(path)
        self.entries = (
            list(entries) if entries is not None else load_script(path, controller.steers)
        )
        if controller.steers and not tick_seconds:
            raise ConfigError("a driving script needs the env's control period (step_seconds)")
        self.tick_seconds = tick_seconds
        self.reset(None, {})

    def reset(self, observation: Any, info: Mapping[str, Any]) -> None:
        self._tick = 0
        self._next = 0
        self._fields: dict[str, Any] = {"steering": 0.0, "throttle": 0.0, "brake": 0.0, "gear": 1}
        self._finish_at_tick: int | None = None
        self.warning = ""

    def next_frame(self, observation: Any, info: Mapping[str, Any]) -> ControlFrame | None:
        if self.controller.takes_clicks:
            return self._grid_frame()
        return self._car_frame()

    def _grid_frame(self) -> ControlFrame | None:
        if self._next >= len(self.entries):
            return None
        entry = self.entries[self._next]
        self._next += 1
        click = entry.get("click")
        control = ControlState(
            buttons=frozenset(entry.get("buttons", ())),
            clicked_cell=tuple(click) if click is not None else None,
            direction=entry.get("move"),
        )
        frame = self.frame(control, {**control.to_raw(), "script_entry": self._next - 1})
        if click is not None and frame.action is None:
            self.warning = f"{self.path.name}: entry {self._next - 1}: {click} is not a neighbour"
        return frame

    def _car_frame(self) -> ControlFrame | None:
        if self._finish_at_tick is not None and self._tick >= self._finish_at_tick:
            return None
        now = self._tick * self.tick_seconds
        buttons: set[str] = set()
        while self._next < len(self.entries) and self.entries[self._next]["t"] <= now + _TIME_EPS:
            entry = self.entries[self._next]
            self._next += 1
            if entry.get("stop"):
                return None
            self._fields.update(
                {k: entry[k] for k in ("steering", "throttle", "brake", "gear") if k in entry}
            )
            buttons.update(entry.get("buttons", ()))
            if self._next == len(self.entries):
                self._finish_at_tick = self._tick + 1
        self._tick += 1
        control = ControlState(**self._fields, buttons=frozenset(buttons))
        return self.frame(control, {**control.to_raw(), "t": now})
