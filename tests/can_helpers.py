"""Shared pieces of the CAN tests: the example rig's frames, senders, logs and input files."""

from __future__ import annotations

import socket
import threading
import time
import uuid
from pathlib import Path

import can
import cantools

from peg_studio.paths import DEVICES_DIR

DBC_CONFIG = DEVICES_DIR / "can-example-dbc.toml"
MAP_CONFIG = DEVICES_DIR / "can-example-map.toml"
DATABASE = cantools.database.load_file(str(DEVICES_DIR / "example-vehicle.dbc"))
STEERING = DATABASE.get_message_by_name("STEERING")
PEDALS = DATABASE.get_message_by_name("PEDALS")
GEAR = DATABASE.get_message_by_name("GEAR")


def frames(angle_deg, throttle_pct, brake_pct, gear=3, counter=0):
    """The example rig's three frames, encoded with the DBC (gear 3 is "D", 1 is "R")."""
    return [
        can.Message(
            arbitration_id=message.frame_id, data=message.encode(values), is_extended_id=False
        )
        for message, values in (
            (STEERING, {"SteeringAngle": angle_deg, "SteeringRate": 0, "SteeringCounter": counter}),
            (PEDALS, {"Throttle": throttle_pct, "Brake": brake_pct, "PedalsCounter": counter}),
            (GEAR, {"Gear": gear}),
        )
    ]


def wait_for(predicate, timeout=2.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.005)
    return False


def virtual_channel(prefix="peg-test"):
    return f"{prefix}-{uuid.uuid4().hex[:8]}"


def free_udp_port():
    """A UDP port nobody uses now: each cross-process test has a multicast bus of its own."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("", 0))
        return probe.getsockname()[1]


class Sender(threading.Thread):
    """Sends messages on a bus, once or every `period` seconds (optionally for `stop_after`)."""

    def __init__(self, channel, messages, period=None, stop_after=None, **bus):
        super().__init__(daemon=True)
        self.bus = can.Bus(**({"interface": "virtual", "channel": channel} | bus))
        self.messages = messages
        self.period = period
        self.stop_after = stop_after
        self.halt = threading.Event()

    def run(self):
        started = time.monotonic()
        while not self.halt.is_set():
            for message in self.messages:
                self.bus.send(message)
            if self.period is None:
                break
            if self.stop_after is not None and time.monotonic() - started > self.stop_after:
                break
            self.halt.wait(self.period)

    def close(self):
        self.halt.set()
        self.join(timeout=2)
        self.bus.shutdown()

    def __enter__(self):
        self.start()
        return self

    def __exit__(self, *exc):
        self.close()


def write_log(path, messages):
    with can.Logger(str(path)) as logger:
        for message in messages:
            logger.on_message_received(message)
    return path


def rig_file(tmp_path, *, interface="virtual", channel=None, port=None, extra="", name="rig.toml"):
    """The bundled DBC example on a bus of the test's own (a virtual channel or a UDP port)."""
    text = DBC_CONFIG.read_text()
    bus = f'interface = "{interface}"\nchannel = "{channel or "239.74.163.2"}"\n'
    if port is not None:
        bus += f"port = {port}\n"
    text = text.replace('interface = "udp_multicast"\nchannel = "239.74.163.2"\n', bus)
    text = text.replace(
        'file = "example-vehicle.dbc"', f'file = "{DEVICES_DIR.as_posix()}/example-vehicle.dbc"'
    )
    text = text.replace("staleness_ms = 200 ", f"{extra}\nstaleness_ms = 200 ")
    path = Path(tmp_path) / name
    path.write_text(text)
    return path
