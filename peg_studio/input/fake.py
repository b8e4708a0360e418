"""A fake joystick behind the device interface, for tests and headless runs.

Under the dummy video driver posted JOYDEVICEADDED events round-trip but no
pygame Joystick can be built, so tests (ours and the studio's) give the
event adapter a FakeBackend instead.
"""

from __future__ import annotations

from dataclasses import dataclass

#: An SDL2 GUID for a Logitech G29 over USB (vendor 046d, product c24f).
G29_GUID = "030000006d0400004fc2000011010000"


@dataclass
class FakeJoystick:
    """Satisfies events.JoystickDevice."""

    guid: str = G29_GUID
    name: str = "Logitech G29 Driving Force Racing Wheel"
    instance_id: int = 0
    num_axes: int = 6
    num_buttons: int = 25


class FakeBackend:
    """Opens FakeJoysticks by device index, as pygame.joystick.Joystick(index) would."""

    def __init__(self, *devices: FakeJoystick) -> None:
        self.devices = list(devices)

    def open(self, device_index: int) -> FakeJoystick:
        return self.devices[device_index]

    def count(self) -> int:
        return len(self.devices)
