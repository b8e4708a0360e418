"""Scripted input for headless runs: timed key presses, clicks, typing, joystick motion.

A script is JSON: a list of steps (or `{"steps": [...]}`), each with one action
and when it happens, counted in frames (60 per simulated second)::

    [
      {"click": "home.task", "after": 2},       # a named widget (see Scene.widgets)
      {"click": "home.task.option.car-2d"},      # an option of the open drop-down, by its text
      {"cell": [0, 1]},                          # a grid cell of the world view (row, col)
      {"key": "space"},                          # press and release a key (pygame key name)
      {"hold": "up", "frames": 90},              # hold a key down for 90 frames
      {"text": "alice"},                         # type into the focused text field
      {"axis": 0, "value": -0.4, "joystick": 0}, # move a joystick axis
      {"button": 3, "joystick": 0},              # press and release a joystick button
      {"device": "removed", "joystick": 0},      # unplug ("removed") or plug ("added") a device
      {"wait": "jobs"},                          # hold the script until background jobs end
      {"screenshot": "docs/images/home.png"}     # save the window
    ]

`after` counts frames from the previous step (default 1); `at` is an absolute
frame. Events are posted to pygame's queue, so they travel the same path as a
person's input.
"""

from __future__ import annotations

import logging
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pygame

from peg_studio.errors import ConfigError
from peg_studio.untrusted import load_json_file, parse_json

_log = logging.getLogger(__name__)

ACTIONS = (
    "click",
    "cell",
    "key",
    "hold",
    "text",
    "axis",
    "button",
    "device",
    "wait",
    "screenshot",
    "mouse",
)
TIMING = ("after", "at", "frames", "value", "joystick", "timeout_s")
WAIT_TIMEOUT_S = 120.0
SETTLE_FRAMES = 3


@dataclass(frozen=True)
class Step:
    """One scripted input at frame `frame`."""

    frame: int
    action: str
    value: Any
    options: dict[str, Any]


def load_script(source: str | Path | list) -> list[Step]:
    """Parse and validate a script (a path, JSON text, or an already-loaded list)."""
    where = "script"
    if isinstance(source, Path) or (
        isinstance(source, str) and not source.lstrip().startswith(("[", "{"))
    ):
        where = str(source)
        data = load_json_file(Path(source), "script file", ConfigError)
    elif isinstance(source, str):
        data = parse_json(source, where, "script", ConfigError)
    else:
        data = source
    if isinstance(data, dict):
        data = data.get("steps")
    if not isinstance(data, list):
        raise ConfigError(f"{where}: a script is a JSON list of steps (or {{'steps': [...]}})")
    steps: list[Step] = []
    frame = 0
    for number, raw in enumerate(data, start=1):
        if not isinstance(raw, dict):
            raise ConfigError(f"{where}: step {number} must be an object like {{'key': 'space'}}")
        actions = [key for key in raw if key in ACTIONS]
        unknown = [key for key in raw if key not in ACTIONS and key not in TIMING]
        if unknown:
            raise ConfigError(
                f"{where}: step {number} has unknown key(s) {', '.join(unknown)}; "
                f"actions: {', '.join(ACTIONS)}; options: {', '.join(TIMING)}"
            )
        if len(actions) != 1:
            raise ConfigError(
                f"{where}: step {number} needs exactly one action of {', '.join(ACTIONS)}"
            )
        if "at" in raw:
            frame = int(raw["at"])
        else:
            frame += int(raw.get("after", 1))
        action = actions[0]
        options = {key: raw[key] for key in raw if key in TIMING}
        if action == "key" or action == "hold":
            _key_code(raw[action], where, number)
        steps.append(Step(frame, action, raw[action], options))
    return steps


def _key_code(name: str, where: str = "script", number: int = 0) -> int:
    try:
        with warnings.catch_warnings():  # key names do not need an initialised display
            warnings.simplefilter("ignore")
            return pygame.key.key_code(str(name))
    except ValueError:
        raise ConfigError(
            f"{where}: step {number}: unknown key name {name!r}; "
            "use pygame key names like 'space', 'up', 'r'"
        ) from None


class ScriptPlayer:
    """Posts a script's events at their frames; install with `app.frame_before.append(player)`."""

    def __init__(self, steps: list[Step]) -> None:
        self.steps = sorted(steps, key=lambda step: step.frame)
        self.frame = 0
        self.index = 0
        self._releases: list[tuple[int, int]] = []
        self._pending_up: list[tuple[str, tuple[int, int]]] = []
        self._waiting_since: float | None = None
        self._idle_since: int | None = None
        self.shift = 0

    @property
    def finished(self) -> bool:
        return self.index >= len(self.steps) and not self._releases and not self._pending_up

    def __call__(self, app: Any) -> None:
        self._post_releases()
        while (
            self.index < len(self.steps) and self.steps[self.index].frame + self.shift <= self.frame
        ):
            step = self.steps[self.index]
            if step.action == "wait" and not self._wait_done(app, step):
                self.shift += 1
                break
            self._perform(app, step)
            self.index += 1
        self.frame += 1

    def _wait_done(self, app: Any, step: Step) -> bool:
        """Jobs idle for the last SETTLE_FRAMES frames (counted from the wait's start at least).

        A click's widget event arrives a frame or two after the click, and the
        job it starts only then; and a scene takes a finished job's result in
        its next frame update, often starting another job (reading sessions,
        then previewing rewards). Idle frames in a row cover both, so the next
        step never acts on a scene that has not yet seen its results.
        """
        if step.value != "jobs":
            raise ConfigError(f"script: unknown wait {step.value!r}; the one wait is 'jobs'")
        if self._idle_since is None:
            self._idle_since, self._waiting_since = self.frame, time.monotonic()
        jobs = app.context.jobs
        jobs.poll()
        if jobs.busy:
            self._idle_since = self.frame
        elif self.frame - self._idle_since >= SETTLE_FRAMES:
            self._idle_since = self._waiting_since = None
            return True
        timeout = float(step.options.get("timeout_s", WAIT_TIMEOUT_S))
        if time.monotonic() - self._waiting_since > timeout:
            raise ConfigError(f"script: background jobs still running after {timeout:.0f} s")
        if jobs.busy:
            time.sleep(0.005)
        return False

    def _post_releases(self) -> None:
        for _what, position in self._pending_up:
            pygame.event.post(
                pygame.event.Event(pygame.MOUSEBUTTONUP, pos=position, button=1, touch=False)
            )
        self._pending_up.clear()
        due = [item for item in self._releases if item[0] <= self.frame]
        self._releases = [item for item in self._releases if item[0] > self.frame]
        for _, key in due:
            _post_key(pygame.KEYUP, key)

    def _perform(self, app: Any, step: Step) -> None:
        joystick = int(step.options.get("joystick", 0))
        if step.action == "click":
            self._click(app, _widget_position(app, str(step.value)), str(step.value))
        elif step.action == "cell":
            row, col = step.value
            scene = app.stack.top
            position = (
                scene.cell_position(int(row), int(col)) if hasattr(scene, "cell_position") else None
            )
            if position is None:
                raise ConfigError(
                    f"script: the {scene.name} scene shows no grid cell ({row}, {col})"
                )
            self._click(app, position, f"cell {row},{col}")
        elif step.action == "mouse":
            pygame.mouse.set_pos(step.value)
            pygame.event.post(
                pygame.event.Event(
                    pygame.MOUSEMOTION, pos=tuple(step.value), rel=(0, 0), buttons=(0, 0, 0)
                )
            )
        elif step.action == "key":
            key = _key_code(step.value)
            _post_key(pygame.KEYDOWN, key)
            self._releases.append((self.frame + 1, key))
        elif step.action == "hold":
            key = _key_code(step.value)
            _post_key(pygame.KEYDOWN, key)
            self._releases.append((self.frame + int(step.options.get("frames", 1)), key))
        elif step.action == "text":
            for character in str(step.value):
                pygame.event.post(pygame.event.Event(pygame.TEXTINPUT, text=character))
        elif step.action == "axis":
            pygame.event.post(
                pygame.event.Event(
                    pygame.JOYAXISMOTION,
                    joy=joystick,
                    instance_id=joystick,
                    axis=int(step.value),
                    value=float(step.options.get("value", 0.0)),
                )
            )
        elif step.action == "button":
            for kind in (pygame.JOYBUTTONDOWN, pygame.JOYBUTTONUP):
                pygame.event.post(
                    pygame.event.Event(
                        kind, joy=joystick, instance_id=joystick, button=int(step.value)
                    )
                )
        elif step.action == "device":
            if step.value == "added":
                pygame.event.post(
                    pygame.event.Event(pygame.JOYDEVICEADDED, device_index=joystick, guid="")
                )
            elif step.value == "removed":
                pygame.event.post(pygame.event.Event(pygame.JOYDEVICEREMOVED, instance_id=joystick))
            else:
                raise ConfigError(
                    f"script: device must be 'added' or 'removed', not {step.value!r}"
                )
        elif step.action == "screenshot":
            app.draw(0.0)
            app.screenshot(Path(step.value))

    def _click(self, app: Any, position: tuple[int, int], what: str) -> None:
        _log.debug("script click on %s at %s", what, position)
        pygame.mouse.set_pos(position)
        pygame.event.post(
            pygame.event.Event(
                pygame.MOUSEMOTION, pos=position, rel=(0, 0), buttons=(0, 0, 0), touch=False
            )
        )
        pygame.event.post(
            pygame.event.Event(pygame.MOUSEBUTTONDOWN, pos=position, button=1, touch=False)
        )
        self._pending_up.append((what, position))


def _widget_position(app: Any, name: str) -> tuple[int, int]:
    scene = app.stack.top
    widgets = scene.widgets() if scene is not None else {}
    rect = widgets.get(name)
    if rect is None:
        available = ", ".join(sorted(widgets)) or "none"
        raise ConfigError(
            f"script: no widget named {name!r} on the {getattr(scene, 'name', '?')} screen; "
            f"available: {available}"
        )
    return rect.center


def _post_key(kind: int, key: int) -> None:
    pygame.event.post(pygame.event.Event(kind, key=key, mod=0, unicode="", scancode=0))
