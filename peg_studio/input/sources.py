"""`open_source(spec, ...)`: every input source by name, and the interactive ones.

Specs: "keyboard", "mouse", "bot:NAME", "script:FILE", "can:FILE",
"wheel[:GUID]". The keyboard and the mouse are one source (arrow keys and
clicks both move in a grid; keys drive the car); the wheel and the keyboard
take device events through `handle`.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from peg_studio.errors import ConfigError
from peg_studio.input.base import InputSource
from peg_studio.input.calibration import Calibration
from peg_studio.input.can_source import CanConfig, CanInput, load_can_config
from peg_studio.input.config_files import suggest
from peg_studio.input.control import ControlFrame, ControlState
from peg_studio.input.controllers import Controller, make_controller
from peg_studio.input.events import (
    AxisMoved,
    CellClicked,
    InputEvent,
    KeyPressed,
    KeyReleased,
    MouseClicked,
)
from peg_studio.input.hid import DeviceMapping, load_profiles, mapping_for, save_calibration
from peg_studio.input.hotplug import DeviceNotice, WheelConnection
from peg_studio.input.keyboard import KeyboardControls
from peg_studio.input.keymap import KeyMap, load_keymap
from peg_studio.worlds import world_of

if TYPE_CHECKING:
    from peg_studio.tasks import Task

SOURCE_KINDS = ("keyboard", "mouse", "bot", "script", "can", "wheel")


def tick_seconds(env: Any) -> float | None:
    """Sim seconds per env step (the car's control period); None for turn-based envs."""
    return getattr(env.unwrapped, "step_seconds", None)


class KeyboardSource(InputSource):
    """Keys and mouse clicks. Grid: a click or an arrow key is one move, else no step.
    Car: held keys ramp steering, throttle and brake every tick."""

    interactive = True

    def __init__(
        self, name: str, controller: Controller, keymap: KeyMap, seconds: float | None
    ) -> None:
        super().__init__(name, controller)
        self.keyboard = KeyboardControls(keymap)
        self.seconds = seconds or 0.0
        self._clicks: deque[tuple[int, int]] = deque()

    def reset(self, observation: Any, info: Mapping[str, Any]) -> None:
        self.keyboard.reset()
        self._clicks.clear()

    def handle(self, events: Iterable[InputEvent]) -> list[DeviceNotice]:
        for event in events:
            if isinstance(event, KeyPressed | KeyReleased):
                self.keyboard.handle(event)
            elif isinstance(event, CellClicked) and self.controller.takes_clicks:
                self._clicks.append(event.cell)
            elif isinstance(event, MouseClicked) and event.world is not None and event.button == 1:
                self._click_world(event.world)
        return []

    def _click_world(self, world: tuple[float, float]) -> None:
        cell = self.controller.cell_at(world)
        if cell is not None:
            self._clicks.append(cell)

    def next_frame(self, observation: Any, info: Mapping[str, Any]) -> ControlFrame:
        control = self.keyboard.tick(self.seconds)
        if self.controller.takes_clicks and self._clicks and control.direction is None:
            control = ControlState(buttons=control.buttons, clicked_cell=self._clicks.popleft())
        raw = control.to_raw()
        raw["keys"] = sorted(self.keyboard.held)
        return self.frame(control, raw)


class WheelSource(InputSource):
    """A wheel and pedals (or gamepad) through pygame joystick events, plus keyboard hotkeys.

    While the wheel is unplugged, frames have no action (the recorder does not
    step) and `warning` says why. `start_calibration()` routes the wheel's
    axis values to a Calibration until `finish_calibration()`.
    """

    interactive = True

    def __init__(
        self,
        controller: Controller,
        connection: WheelConnection,
        keymap: KeyMap,
        config_dir: Path | None = None,
    ) -> None:
        super().__init__("wheel", controller)
        self.connection = connection
        self.keyboard = KeyboardControls(keymap)
        self.config_dir = config_dir
        self.calibration: Calibration | None = None
        self.warning = "No wheel connected: plug one in."

    def handle(self, events: Iterable[InputEvent]) -> list[DeviceNotice]:
        notices = []
        for event in events:
            if isinstance(event, KeyPressed | KeyReleased):
                self.keyboard.handle(event)
                continue
            device = self.connection.device
            if (
                self.calibration is not None
                and isinstance(event, AxisMoved)
                and device is not None
                and event.instance_id == device.instance_id
            ):
                self.calibration.feed(event.axis, event.value)
            notice = self.connection.handle(event)
            if notice is not None:
                notices.append(notice)
                self._update_status()
        return notices

    def _update_status(self) -> None:
        device = self.connection.device
        if device is not None:
            self.name = f"wheel:{device.name} ({device.guid})"
            self.warning = ""
        elif self.connection.wanted_guid is not None and self.connection.reader is not None:
            self.warning = "Wheel unplugged: recording paused. Plug it back in to resume."
        else:
            self.warning = "No wheel connected: plug one in."

    def start_calibration(self) -> Calibration:
        base = self.connection.reader.mapping if self.connection.reader is not None else None
        self.calibration = Calibration(base=base)
        return self.calibration

    def finish_calibration(self, save: bool = True) -> DeviceMapping | None:
        """Apply a finished calibration (saved per GUID when `save`); None if unfinished."""
        calibration, self.calibration = self.calibration, None
        device = self.connection.device
        if calibration is None or not calibration.done or device is None:
            return None
        mapping = calibration.result()
        if save:
            save_calibration(device.guid, device.name, mapping, self.config_dir)
        self.connection.use_mapping(mapping)
        return mapping

    def next_frame(self, observation: Any, info: Mapping[str, Any]) -> ControlFrame:
        hotkeys = self.keyboard.tick(0.0).buttons
        reader = self.connection.reader
        if not self.connection.connected or reader is None or self.calibration is not None:
            control = ControlState(buttons=hotkeys)
            return ControlFrame(None, control, {"connected": self.connection.connected})
        wheel = reader.controls()
        control = ControlState(
            wheel.steering, wheel.throttle, wheel.brake, wheel.gear, wheel.buttons | hotkeys
        )
        return self.frame(control, {**control.to_raw(), **reader.raw()})


class CanSource(InputSource):
    """Controls from a CAN bus; with `pace`, frames come at the env's control rate in real time."""

    def __init__(
        self,
        config: CanConfig,
        controller: Controller,
        seconds: float,
        *,
        pace: bool = True,
        bus: Any = None,
    ) -> None:
        name = f"can:{config.path.name if config.path else config.name}"
        super().__init__(name, controller)
        self.config = config
        self.seconds = seconds
        self.pace = pace
        self.input = CanInput(config, bus=bus)
        self._due: float | None = None

    def _wait_for_tick(self) -> None:
        now = time.monotonic()
        if self._due is None or self._due < now - self.seconds:
            self._due = now  # first tick, or fell behind: never burst to catch up
        elif self._due > now:
            time.sleep(self._due - now)
        self._due += self.seconds

    def next_frame(self, observation: Any, info: Mapping[str, Any]) -> ControlFrame | None:
        if self.pace:
            self._wait_for_tick()
        snapshot = self.input.snapshot()
        self.warning = snapshot.warning
        finish = self.config.finish_after_s
        if (
            finish is not None
            and snapshot.last_frame_ns is not None
            and snapshot.host_ns - snapshot.last_frame_ns > finish * 1e9
        ):
            return None
        return self.frame(snapshot.control, snapshot.to_raw())

    def close(self) -> None:
        self.input.close()


def _require_steering(controller: Controller, spec: str) -> None:
    if not controller.steers:
        raise ConfigError(
            f"input {spec!r} steers a vehicle (the car tasks); for this task use keyboard, "
            "mouse, bot:NAME or script:FILE"
        )


def open_source(
    spec: str,
    *,
    task: Task,
    env: Any,
    seed: int = 0,
    pace: bool = True,
    keymap: KeyMap | None = None,
    config_dir: Path | None = None,
) -> InputSource:
    """The input source named by `spec` for `env` (checked against its action space).

    `pace` (CAN only): deliver frames at the env's control rate in real time,
    as headless recording needs; the studio, which paces itself, passes False.
    """
    kind, _, argument = spec.partition(":")
    if kind not in SOURCE_KINDS:
        raise ConfigError(
            f"unknown input {spec!r}{suggest(kind, SOURCE_KINDS)}; valid: keyboard, mouse, "
            "bot:NAME, script:FILE, can:FILE, wheel[:GUID]"
        )
    controller = make_controller(env)
    if task is not None and world_of(task) is not world_of(env):
        raise ConfigError(
            f"task {task.name!r} is a {world_of(task).name} task "
            f"but its env is a {world_of(env).name} env"
        )
    if kind in ("bot", "script", "can") and not argument:
        raise ConfigError(
            f"input {kind} needs a value: {kind}:{'NAME' if kind == 'bot' else 'FILE'}"
        )
    if kind in ("keyboard", "mouse"):
        if argument:
            raise ConfigError(f"input {kind} takes no value, got {spec!r}")
        return KeyboardSource(kind, controller, keymap or load_keymap(), tick_seconds(env))
    if kind == "bot":
        from peg_studio.input.bots import make_bot

        return make_bot(argument, env, controller, seed)
    if kind == "script":
        from peg_studio.input.script import ScriptSource

        return ScriptSource(argument, controller, tick_seconds(env))
    _require_steering(controller, spec)
    if kind == "can":
        return CanSource(load_can_config(argument), controller, tick_seconds(env) or 0.1, pace=pace)
    profiles = load_profiles()
    connection = WheelConnection(
        lambda device: mapping_for(device.guid, device.name, profiles, config_dir=config_dir),
        wanted_guid=argument or None,
    )
    return WheelSource(controller, connection, keymap or load_keymap(), config_dir)


__all__ = [
    "SOURCE_KINDS",
    "CanSource",
    "InputSource",
    "KeyboardSource",
    "WheelSource",
    "open_source",
    "tick_seconds",
]
