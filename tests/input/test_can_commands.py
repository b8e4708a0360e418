"""`peg-studio can-replay` and `can-monitor` on a virtual bus, with logs from can.Logger."""

import subprocess
import sys
import threading
import time
import uuid

import can
import cantools
import pytest

from peg_studio.cli import main
from peg_studio.input.can_source import CanInput, load_can_config
from peg_studio.paths import DEVICES_DIR

DATABASE = cantools.database.load_file(str(DEVICES_DIR / "example-vehicle.dbc"))
STEERING = DATABASE.get_message_by_name("STEERING")
PEDALS = DATABASE.get_message_by_name("PEDALS")
GAP_S = 0.05


def recorded_frames(count=5, start=1000.0):
    """Steering sweeping right and throttle rising, GAP_S apart, as a rig would log them."""
    messages = []
    for index in range(count):
        t = start + index * GAP_S
        messages.append(
            can.Message(
                timestamp=t,
                arbitration_id=STEERING.frame_id,
                is_extended_id=False,
                data=STEERING.encode(
                    {
                        "SteeringAngle": 45.0 * (index % 10),
                        "SteeringRate": 0,
                        "SteeringCounter": index,
                    }
                ),
            )
        )
        messages.append(
            can.Message(
                timestamp=t + 0.001,
                arbitration_id=PEDALS.frame_id,
                is_extended_id=False,
                data=PEDALS.encode(
                    {"Throttle": 10.0 * (index % 10), "Brake": 0, "PedalsCounter": index}
                ),
            )
        )
    return messages


def write_log(path, messages):
    with can.Logger(str(path)) as logger:
        for message in messages:
            logger.on_message_received(message)
    return path


class Capture:
    """Listener that keeps each frame with the host time it arrived."""

    def __init__(self):
        self.received = []

    def __call__(self, message):
        self.received.append((time.monotonic(), message))


@pytest.fixture
def channel():
    return f"peg-replay-{uuid.uuid4().hex[:8]}"


@pytest.mark.parametrize("suffix", [".asc", ".blf", ".log"])
def test_replay_keeps_order_data_and_timing(tmp_path, channel, suffix, capsys):
    messages = recorded_frames()
    log = write_log(tmp_path / f"drive{suffix}", messages)
    capture = Capture()
    bus = can.Bus(interface="virtual", channel=channel)
    notifier = can.Notifier(bus, [capture], timeout=0.01)
    config = load_can_config(DEVICES_DIR / "can-example-dbc.toml").with_bus("virtual", channel)
    try:
        with CanInput(config) as source:
            assert (
                main(["can-replay", str(log), "--interface", "virtual", "--channel", channel]) == 0
            )
            deadline = time.monotonic() + 2
            while time.monotonic() < deadline and (
                len(capture.received) < len(messages) or source.snapshot().frames < len(messages)
            ):
                time.sleep(0.005)  # both receive threads must have seen every frame
            snapshot = source.snapshot()
    finally:
        notifier.stop()
        bus.shutdown()
    assert f"replayed {len(messages)} frames" in capsys.readouterr().out
    got = [(m.arbitration_id, bytes(m.data)) for _, m in capture.received]
    assert got == [(m.arbitration_id, bytes(m.data)) for m in messages]
    # original timing: no frame leaves before its logged offset, and none lags far behind it
    arrived = [t - capture.received[0][0] for t, _ in capture.received]
    logged = [m.timestamp - messages[0].timestamp for m in messages]
    lags = [a - b for a, b in zip(arrived, logged, strict=True)]
    assert all(-0.03 < lag < 0.25 for lag in lags), lags  # receive-thread jitter
    assert arrived[-1] > logged[-1] - 0.03
    assert snapshot.control.steering == pytest.approx(180 / 450)
    assert snapshot.control.throttle == pytest.approx(0.4)


def test_replay_ignore_timing_and_errors(tmp_path, channel, capsys):
    log = write_log(tmp_path / "drive.asc", recorded_frames(count=20))
    started = time.monotonic()
    assert (
        main(
            [
                "can-replay",
                str(log),
                "--interface",
                "virtual",
                "--channel",
                channel,
                "--ignore-timing",
            ]
        )
        == 0
    )
    assert time.monotonic() - started < 0.5  # with the log's timing: 0.95 s
    assert main(["can-replay", str(tmp_path / "none.asc"), "--channel", channel]) == 1
    (tmp_path / "notes.xyz").write_text("hello")
    assert main(["can-replay", str(tmp_path / "notes.xyz"), "--channel", channel]) == 1
    err = capsys.readouterr().err
    assert "none.asc: log file not found" in err
    assert "not a CAN log" in err and "Traceback" not in err
    assert main(["can-replay", str(log), "--interface", "pcan"]) == 1
    assert "give --channel for the 'pcan' interface" in capsys.readouterr().err


def test_replay_in_a_subprocess_says_virtual_stays_in_it(tmp_path):
    log = write_log(tmp_path / "drive.log", recorded_frames(count=3))
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "peg_studio",
            "can-replay",
            str(log),
            "--interface",
            "virtual",
            "--channel",
            "peg-sub",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr
    assert "replayed 6 frames from drive.log onto virtual peg-sub" in result.stdout
    assert "reaches only buses in this process" in result.stderr


class Repeater(threading.Thread):
    """Sends the same frames every 10 ms until stopped (outlives a slow command start-up)."""

    def __init__(self, channel, messages):
        super().__init__(daemon=True)
        self.channel, self.messages, self.halt = channel, messages, threading.Event()

    def run(self):
        bus = can.Bus(interface="virtual", channel=self.channel)
        while not self.halt.wait(0.01):
            for message in self.messages:
                bus.send(message)
        bus.shutdown()

    def __enter__(self):
        self.start()
        return self

    def __exit__(self, *exc):
        self.halt.set()
        self.join(timeout=2)


def test_monitor_prints_one_line_per_control(channel, capsys):
    frames = [m for m in recorded_frames() if m.data[4] == 3]  # the 135 deg, 30 % pair
    config = str(DEVICES_DIR / "can-example-map.toml")
    with Repeater(channel, frames):
        timing = ["--duration", "0.4", "--interval", "0.1"]
        code = main(
            [
                "can-monitor",
                "--map",
                config,
                "--interface",
                "virtual",
                "--channel",
                channel,
                *timing,
            ]
        )
    assert code == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[0] == f"Example rig (byte map): virtual {channel}"
    blocks = out.split("\n\n")[:-1]
    assert 2 <= len(blocks) <= 5
    last = blocks[-1].splitlines()
    assert last[0].split()[:3] == ["steering", "+0.300", "0x100[0:2]"]
    assert last[1].split()[:2] == ["throttle", "0.300"]
    assert last[2].split()[:2] == ["brake", "0.000"]
    assert "gear" in last[3] and "never seen" in last[3]
    assert all(len(line) <= 160 for line in lines)


def test_monitor_with_a_dbc_and_raw(channel, capsys):
    frames = recorded_frames(count=2)[2:]
    other = can.Message(arbitration_id=0x7FF, data=b"\x01")
    dbc = str(DEVICES_DIR / "example-vehicle.dbc")
    base = ["--interface", "virtual", "--channel", channel, "--duration", "0.2"]
    with Repeater(channel, [*frames, other]):
        assert main(["can-monitor", "--dbc", dbc, *base, "--interval", "0.1"]) == 0
        assert main(["can-monitor", *base, "--interval", "0.1"]) == 0
    out = capsys.readouterr().out
    assert "STEERING (0x100): SteeringAngle=45 deg  SteeringRate=0 deg/s  SteeringCounter=1" in out
    assert "PEDALS (0x101): Throttle=10 %" in out and "other ids" in out
    assert "0x100: c2 01 00 00 01" in out  # 450 (0.1 deg) little-endian
    assert main(["can-monitor", "--duration", "0.1"]) == 1
    assert "give --interface and --channel" in capsys.readouterr().err


def test_a_bus_that_does_not_open_points_at_the_flags(tmp_path, capsys):
    log = write_log(tmp_path / "drive.asc", recorded_frames(count=2))
    assert main(["can-replay", str(log), "--interface", "nosuchbus", "--channel", "x"]) == 1
    assert main(["can-monitor", "--interface", "nosuchbus", "--channel", "x"]) == 1
    errors = capsys.readouterr().err.splitlines()
    assert len(errors) == 2
    assert all("'nosuchbus'" in line and "check --interface, --channel" in line for line in errors)


def test_discover_lists_what_changes_only_with_the_movement(channel, capsys):
    """A counter ticks on its own (not listed); the steering moves only in the second phase."""
    moving = threading.Event()

    def bus_traffic():
        bus = can.Bus(interface="virtual", channel=channel)
        tick = 0
        while not halt.wait(0.01):
            tick += 1
            angle = 90.0 + 5 * (tick % 20) if moving.is_set() else 90.0
            steering = {"SteeringAngle": angle, "SteeringRate": 0, "SteeringCounter": tick % 256}
            for frame in (
                can.Message(
                    arbitration_id=0x100, data=STEERING.encode(steering), is_extended_id=False
                ),
                can.Message(
                    arbitration_id=0x7FF, data=bytes([tick % 256, 7]), is_extended_id=False
                ),
            ):
                bus.send(frame)
        bus.shutdown()

    halt = threading.Event()
    thread = threading.Thread(target=bus_traffic, daemon=True)
    thread.start()
    timer = threading.Timer(0.5, moving.set)
    timer.start()
    try:
        dbc = str(DEVICES_DIR / "example-vehicle.dbc")
        args = ["--interface", "virtual", "--channel", channel, "--dbc", dbc]
        assert (
            main(["can-monitor", *args, "--discover", "--baseline", "0.3", "--duration", "0.8"])
            == 0
        )
    finally:
        halt.set()
        thread.join(timeout=2)
        timer.cancel()
    out = capsys.readouterr().out
    report = out.split("Changed only while you moved")[1].splitlines()[1:]
    assert report[0].startswith("0x100 STEERING: bytes 0, 1 changed (")
    assert report[1].startswith("    SteeringAngle: 90 .. ")
    assert 'message = "STEERING", signal = "SteeringAngle"' in report[1]
    assert not any("0x7ff" in line or "SteeringCounter" in line for line in report)
