"""The InputSource interface every source implements (keyboard, wheel, CAN, script, bot)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from peg_studio.input.control import ControlFrame, ControlState
from peg_studio.input.controllers import Controller
from peg_studio.input.events import InputEvent
from peg_studio.input.hotplug import DeviceNotice


class InputSource:
    """One demonstrator's inputs, one ControlFrame per simulation tick.

    `name` is recorded as the session's input device. `next_frame` returns None
    when the source has finished (end of a script); a frame whose action is None
    means "no step this tick" (a grid waiting for a click, an unplugged wheel).
    Interactive sources take device events through `handle`, which returns
    notices to show (device added or removed; `notice.pause` asks the recorder
    to pause). `warning` is a standing problem to display (stale CAN bus, no
    wheel), or "".
    """

    interactive = False
    raw_log_suffix: str | None = None
    """Sources that keep their device's raw traffic beside each session name its file type
    (CAN: ".blf" or ".asc"); `log_raw` then starts and stops that log."""

    def __init__(self, name: str, controller: Controller) -> None:
        self.name = name
        self.controller = controller
        self.warning = ""
        self.dead_input = ""
        """Set when the device has given nothing usable since it was opened (a dead bus, the
        wrong input file): what the recorder warns about, or refuses with --require-input."""

    def reset(self, observation: Any, info: Mapping[str, Any]) -> None:
        """A new episode began."""

    def handle(self, events: Iterable[InputEvent]) -> list[DeviceNotice]:
        """Take device events from the adapter; non-interactive sources ignore them."""
        return []

    def next_frame(self, observation: Any, info: Mapping[str, Any]) -> ControlFrame | None:
        raise NotImplementedError

    def log_raw(self, path: Path | None) -> None:
        """Log the device's raw traffic to `path` from now on (None: finish the log)."""

    def close(self) -> None:
        """Release devices and threads; safe to call twice."""

    def frame(self, control: ControlState, raw: Mapping[str, Any]) -> ControlFrame:
        """The frame for a control state: action through the controller, raw values kept."""
        return ControlFrame(self.controller.action(control), control, dict(raw))

    def __enter__(self) -> InputSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
