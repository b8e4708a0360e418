"""Device events as plain data: what the pygame adapter emits and the pure layers consume.

Only `peg_studio.input.pygame_events` builds these from the pygame queue;
tests and scripts build them directly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable


@runtime_checkable
class JoystickDevice(Protocol):
    """What the input layer needs from a joystick, wheel or pedal set.

    pygame's `Joystick` satisfies it (via `get_guid()`/`get_name()`/...
    wrapped in `pygame_events.PygameJoystick`); tests use a fake, since no
    `Joystick` can be built under the dummy video driver.
    """

    @property
    def guid(self) -> str: ...

    @property
    def name(self) -> str: ...

    @property
    def instance_id(self) -> int: ...

    @property
    def num_axes(self) -> int: ...

    @property
    def num_buttons(self) -> int: ...


@dataclass(frozen=True)
class KeyPressed:
    """A key went down; `key` is its pygame name ("left", "space", "a", ...)."""

    key: str


@dataclass(frozen=True)
class KeyReleased:
    key: str


@dataclass(frozen=True)
class MouseClicked:
    """A mouse button went down at screen pixel `pos`; `world` is set when the
    adapter was given a screen-to-world transform (the studio's view)."""

    pos: tuple[int, int]
    button: int = 1
    world: tuple[float, float] | None = None


@dataclass(frozen=True)
class CellClicked:
    """A grid cell (row, col) was clicked (the studio or a script resolved the pixel)."""

    cell: tuple[int, int]


@dataclass(frozen=True)
class DeviceAdded:
    """A joystick appeared; `device` is None when it could not be opened."""

    device_index: int
    device: JoystickDevice | None
    reason: str = ""


@dataclass(frozen=True)
class DeviceRemoved:
    instance_id: int


@dataclass(frozen=True)
class AxisMoved:
    instance_id: int
    axis: int
    value: float


@dataclass(frozen=True)
class JoyButtonPressed:
    instance_id: int
    button: int


@dataclass(frozen=True)
class JoyButtonReleased:
    instance_id: int
    button: int


InputEvent = (
    KeyPressed
    | KeyReleased
    | MouseClicked
    | CellClicked
    | DeviceAdded
    | DeviceRemoved
    | AxisMoved
    | JoyButtonPressed
    | JoyButtonReleased
)
