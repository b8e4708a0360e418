"""The one module that reads pygame events: translates them into plain input events.

Keys become their pygame names, mouse clicks carry screen (and, given the
studio's camera, world) coordinates, and joystick events carry instance ids.
A JOYDEVICEADDED opens the device through a backend: the real one wraps
`pygame.joystick.Joystick`; tests pass `peg_studio.input.fake.FakeBackend`,
because no Joystick can be built under the dummy video driver.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

import pygame

from peg_studio.input.events import (
    AxisMoved,
    DeviceAdded,
    DeviceRemoved,
    InputEvent,
    JoyButtonPressed,
    JoyButtonReleased,
    JoystickDevice,
    KeyPressed,
    KeyReleased,
    MouseClicked,
)


class PygameJoystick:
    """A pygame Joystick behind the JoystickDevice interface."""

    def __init__(self, joystick: Any) -> None:
        self._joystick = joystick  # keeping a reference keeps the device open

    @property
    def guid(self) -> str:
        return self._joystick.get_guid()

    @property
    def name(self) -> str:
        return self._joystick.get_name()

    @property
    def instance_id(self) -> int:
        return self._joystick.get_instance_id()

    @property
    def num_axes(self) -> int:
        return self._joystick.get_numaxes()

    @property
    def num_buttons(self) -> int:
        return self._joystick.get_numbuttons()


class PygameJoystickBackend:
    """Opens real joysticks by device index."""

    def open(self, device_index: int) -> JoystickDevice:
        if not pygame.joystick.get_init():
            pygame.joystick.init()
        return PygameJoystick(pygame.joystick.Joystick(device_index))


class EventAdapter:
    """`process(pygame events) -> input events`; events it does not know are left out.

    `screen_to_world` (pixel -> world point, the studio's camera) adds world
    coordinates to mouse clicks so a grid source can find the clicked cell.
    """

    def __init__(
        self,
        backend: Any = None,
        screen_to_world: Callable[[tuple[int, int]], tuple[float, float]] | None = None,
    ) -> None:
        self.backend = backend if backend is not None else PygameJoystickBackend()
        self.screen_to_world = screen_to_world
        self.devices: dict[int, JoystickDevice] = {}

    def process(self, events: Iterable[Any]) -> list[InputEvent]:
        translated: list[InputEvent] = []
        for event in events:
            item = self._translate(event)
            if item is not None:
                translated.append(item)
        return translated

    def _translate(self, event: Any) -> InputEvent | None:
        kind = event.type
        if kind == pygame.KEYDOWN:
            return KeyPressed(pygame.key.name(event.key))
        if kind == pygame.KEYUP:
            return KeyReleased(pygame.key.name(event.key))
        if kind == pygame.MOUSEBUTTONDOWN:
            pos = (int(event.pos[0]), int(event.pos[1]))
            world = self.screen_to_world(pos) if self.screen_to_world is not None else None
            return MouseClicked(pos, int(event.button), world)
        if kind == pygame.JOYDEVICEADDED:
            return self._open(int(event.device_index))
        if kind == pygame.JOYDEVICEREMOVED:
            self.devices.pop(int(event.instance_id), None)
            return DeviceRemoved(int(event.instance_id))
        if kind == pygame.JOYAXISMOTION:
            return AxisMoved(int(event.instance_id), int(event.axis), float(event.value))
        if kind == pygame.JOYBUTTONDOWN:
            return JoyButtonPressed(int(event.instance_id), int(event.button))
        if kind == pygame.JOYBUTTONUP:
            return JoyButtonReleased(int(event.instance_id), int(event.button))
        return None

    def _open(self, device_index: int) -> DeviceAdded:
        try:
            device = self.backend.open(device_index)
        except (pygame.error, IndexError, OSError) as error:
            return DeviceAdded(device_index, None, str(error))
        self.devices[device.instance_id] = device
        return DeviceAdded(device_index, device)
