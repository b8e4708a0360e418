"""`open_source(spec, ...)`: every input source by name, and the interactive ones.

Specs: "keyboard", "mouse", "bot:NAME", "script:FILE", "can:FILE",
"wheel[:GUID]". The keyboard and the mouse are one source (arrow keys and
clicks both move in a grid; keys drive the car); the wheel and the keyboard
take device events through `handle`.
"""

from __future__ import annotations

import itertools
import os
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
    """Controls from a CAN bus; with `pace`, frames come at the env's control rate in real time.

    With `replay`, a log is played onto a bus of this process (its own `virtual`
    channel) and the source finishes once the log is done. `dead_input` says when
    no mapped frame came within DEAD_INPUT_S of opening (a dead bus, the wrong
    input file, or a bus that cannot reach another process).
    """

    def __init__(
        self,
        config: CanConfig,
        controller: Controller,
        seconds: float,
        *,
        pace: bool = True,
        bus: Any = None,
        replay: Path | None = None,
    ) -> None:
        from peg_studio.input.can_log import LogPlayer

        name = f"can:{config.path.name if config.path else config.name}"
        super().__init__(name, controller)
        self.player: LogPlayer | None = None
        if replay is not None:
            channel = f"peg-replay-{os.getpid()}-{next(_REPLAY_CHANNELS)}"
            config = config.with_bus(interface="virtual", channel=channel)
            self.player = LogPlayer(Path(replay), channel)
        self.config = config
        self.seconds = seconds
        self.pace = pace
        self.input = CanInput(config, bus=bus)
        if config.raw_log != "off":
            self.raw_log_suffix = f".{config.raw_log}"
        self._due: float | None = None

    def _wait_for_tick(self) -> None:
        now = time.monotonic()
        if self._due is None or self._due < now - self.seconds:
            self._due = now  # first tick, or fell behind: never burst to catch up
        elif self._due > now:
            time.sleep(self._due - now)
        self._due += self.seconds

    def next_frame(self, observation: Any, info: Mapping[str, Any]) -> ControlFrame | None:
        if self.player is not None and not self.player.is_alive() and self.player.sent == 0:
            self._start_replay()
        if self.pace:
            self._wait_for_tick()
        snapshot = self.input.snapshot()
        self.dead_input = self.input.receiver.dead_input()  # "" again once frames decode
        self.warning = "; ".join(
            part for part in (self.dead_input or snapshot.warning, self._replay_news()) if part
        )
        if self._finished(snapshot):
            return None
        return self.frame(snapshot.control, snapshot.to_raw())

    def _start_replay(self) -> None:
        """Play the log from the first tick (a take started before logs every frame of it);
        a paced source (headless record, whose take is under way) waits for the log's first
        values, so the take does not begin neutral. The studio's loop never waits."""
        assert self.player is not None
        self.player.start()
        deadline = time.monotonic() + (REPLAY_START_S if self.pace else 0.0)
        while time.monotonic() < deadline and not self.player.finished.is_set():
            if not self.input.snapshot().stale:
                return
            time.sleep(0.002)

    def _replay_news(self) -> str:
        player = self.player
        if player is None:
            return ""
        return player.error or (player.warnings[-1] if player.warnings else "")

    def _finished(self, snapshot: Any) -> bool:
        """The log played to its end and every frame of it arrived, or the bus fell silent
        for the input file's finish_after_ms."""
        if self.player is not None and self.player.finished.is_set():
            return snapshot.frames >= self.player.sent or bool(self.player.error)
        finish = self.config.finish_after_s
        return (
            finish is not None
            and snapshot.last_frame_ns is not None
            and snapshot.host_ns - snapshot.last_frame_ns > finish * 1e9
        )

    def log_raw(self, path: Path | None) -> None:
        self.input.log_raw(path)

    def close(self) -> None:
        if self.player is not None:
            self.player.stop()
        self.input.close()


_REPLAY_CHANNELS = itertools.count(1)
REPLAY_START_S = 1.0
"""Longest wait at the first tick for a replayed log's first values."""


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
    replay: Path | None = None,
) -> InputSource:
    """The input source named by `spec` for `env` (checked against its action space).

    `pace` (CAN only): deliver frames at the env's control rate in real time,
    as headless recording needs; the studio, which paces itself, passes False.
    `replay` (CAN only): a CAN log played onto the source's own bus in this process.
    """
    kind, _, argument = spec.partition(":")
    if kind not in SOURCE_KINDS:
        raise ConfigError(
            f"unknown input {spec!r}{suggest(kind, SOURCE_KINDS)}; valid: keyboard, mouse, "
            "bot:NAME, script:FILE, can:FILE, wheel[:GUID]"
        )
    if replay is not None and kind != "can":
        raise ConfigError(f"--replay LOG plays a CAN log: it needs --input can:FILE, not {spec!r}")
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
        seconds = tick_seconds(env) or 0.1
        config = load_can_config(argument)
        return CanSource(config, controller, seconds, pace=pace, replay=replay)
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
