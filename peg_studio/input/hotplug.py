"""Which wheel is in use, across unplugging and re-plugging.

`WheelConnection` takes device events, picks the device to drive with
(a wanted GUID, or the first one that appears), and reports every change as
a `DeviceNotice`: removal of the active device asks the recorder to pause;
re-plugging the same GUID resumes with the same mapping (a re-plugged
device's axes count as unmoved again, per the first-motion rule).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from peg_studio.input.events import (
    AxisMoved,
    DeviceAdded,
    DeviceRemoved,
    InputEvent,
    JoyButtonPressed,
    JoyButtonReleased,
    JoystickDevice,
)
from peg_studio.input.hid import DeviceMapping, WheelReader

#: DeviceNotice kinds.
ADDED, CONNECTED, REMOVED = "added", "connected", "removed"
RECONNECTED, IGNORED, FAILED = "reconnected", "ignored", "failed"


@dataclass(frozen=True)
class DeviceNotice:
    """Something the person should see; `pause`/`resume` tell the recorder what to do."""

    kind: str
    message: str
    guid: str = ""
    name: str = ""
    pause: bool = False
    resume: bool = False


class WheelConnection:
    """Tracks the active wheel; feeds its axis and button events to a WheelReader."""

    def __init__(
        self,
        mapping_for: Callable[[JoystickDevice], DeviceMapping],
        wanted_guid: str | None = None,
    ) -> None:
        self._mapping_for = mapping_for
        self.wanted_guid = wanted_guid.lower() if wanted_guid else None
        self.device: JoystickDevice | None = None
        self.reader: WheelReader | None = None
        self._lost_guid: str | None = None

    @property
    def connected(self) -> bool:
        return self.device is not None

    def use_mapping(self, mapping: DeviceMapping) -> None:
        """Switch the active device to a new mapping (after calibration)."""
        if self.reader is not None:
            values = self.reader.axis_values
            self.reader = WheelReader(mapping)
            self.reader.axis_values.update(values)

    def handle(self, event: InputEvent) -> DeviceNotice | None:
        if isinstance(event, DeviceAdded):
            return self._added(event)
        if isinstance(event, DeviceRemoved):
            return self._removed(event)
        active = self.device is not None and self.reader is not None
        if isinstance(event, AxisMoved) and active and event.instance_id == self.device.instance_id:
            self.reader.handle_axis(event.axis, event.value)
        elif (
            isinstance(event, JoyButtonPressed | JoyButtonReleased)
            and active
            and event.instance_id == self.device.instance_id
        ):
            self.reader.handle_button(event.button, isinstance(event, JoyButtonPressed))
        return None

    def _added(self, event: DeviceAdded) -> DeviceNotice:
        device = event.device
        if device is None:
            reason = event.reason or "unknown error"
            return DeviceNotice(
                FAILED, f"A controller was plugged in but cannot be opened: {reason}"
            )
        guid = device.guid.lower()
        if self.device is not None or (self.wanted_guid and guid != self.wanted_guid):
            return DeviceNotice(ADDED, f"{device.name} connected (not used).", guid, device.name)
        self.device = device
        if self.reader is not None and self._lost_guid == guid:
            self.reader.forget_axes()
            self._lost_guid = None
            return DeviceNotice(
                RECONNECTED,
                f"{device.name} reconnected: resuming with the same mapping.",
                guid,
                device.name,
                resume=True,
            )
        self.reader = WheelReader(self._mapping_for(device))
        self._lost_guid = None
        return DeviceNotice(
            CONNECTED,
            f"{device.name} connected ({self.reader.mapping.source}).",
            guid,
            device.name,
            resume=True,
        )

    def _removed(self, event: DeviceRemoved) -> DeviceNotice:
        if self.device is None or event.instance_id != self.device.instance_id:
            return DeviceNotice(IGNORED, "A controller that was not in use was unplugged.")
        device, self.device = self.device, None
        self._lost_guid = device.guid.lower()
        if self.wanted_guid is None:
            self.wanted_guid = self._lost_guid  # only the same device may take over
        return DeviceNotice(
            REMOVED,
            f"{device.name} unplugged: recording paused. Plug it back in to resume.",
            self._lost_guid,
            device.name,
            pause=True,
        )
