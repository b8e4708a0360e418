"""CAN input on a real python-can `virtual` bus with a sender thread: DBC and byte-map
decoding, staleness, garbage frames."""

import can
import pytest
from can_helpers import (
    DBC_CONFIG,
    MAP_CONFIG,
    Sender,
    frames,
    virtual_channel,
    wait_for,
)

from peg_studio.errors import ConfigError, DeviceError
from peg_studio.input.can_source import BusOptions, CanInput, CanReceiver, load_can_config, open_bus
from peg_studio.input.control import NEUTRAL


@pytest.fixture
def channel():
    return virtual_channel()


@pytest.mark.parametrize("config_path", [DBC_CONFIG, MAP_CONFIG], ids=["dbc", "map"])
def test_decodes_steering_pedals_and_gear(config_path, channel):
    config = load_can_config(config_path).with_bus("virtual", channel)
    with CanInput(config) as source:
        assert source.snapshot().stale and "waiting for" in source.snapshot().warning
        sender = Sender(channel, frames(-225.0, 40.0, 12.5, gear=1))
        sender.start()
        assert wait_for(lambda: source.snapshot().decoded == 3)
        sender.close()
        snap = source.snapshot()
    assert not snap.stale and snap.warning == ""
    assert snap.control.steering == pytest.approx(-0.5)
    assert snap.control.throttle == pytest.approx(0.4)
    assert snap.control.brake == pytest.approx(0.125)
    assert snap.control.gear == -1  # raw gear 1 is the DBC's "R"
    assert snap.undecodable == 0 and snap.frames == 3
    assert snap.bus_timestamp is not None and snap.bus_timestamp > 0
    raw = snap.to_raw()
    assert raw["host_monotonic_ns"] == snap.host_ns and raw["can"] == snap.values
    assert raw["gear_mode"] == "reverse"


def test_dbc_and_byte_map_agree_on_every_frame():
    """The DBC example calibrates steering in degrees, the byte map scales it: same controls."""
    dbc, byte_map = (CanReceiver(load_can_config(p)) for p in (DBC_CONFIG, MAP_CONFIG))
    for angle, throttle, brake in ((450, 100, 0), (-450, 0, 100), (12.3, 55.5, 3.1)):
        for receiver in (dbc, byte_map):
            for message in frames(angle, throttle, brake):
                receiver.on_message(message.arbitration_id, message.data, 0.0)
        a, b = dbc.snapshot().control, byte_map.snapshot().control
        assert (a.steering, a.throttle, a.brake, a.gear) == pytest.approx(
            (b.steering, b.throttle, b.brake, b.gear)
        )
        assert a.steering == pytest.approx(angle / 450)


def test_out_of_range_values_are_clipped():
    receiver = CanReceiver(load_can_config(MAP_CONFIG))
    steering = (30000).to_bytes(2, "little", signed=True)  # 3000 deg: beyond full lock
    receiver.on_message(0x100, steering + bytes(6), 1.0)
    receiver.on_message(0x101, (2000).to_bytes(2, "little") + bytes(6), 1.0)
    assert receiver.snapshot().control.steering == 1.0
    assert receiver.snapshot().control.throttle == 1.0


def test_staleness_gives_neutral_controls_and_a_warning(channel):
    config = load_can_config(MAP_CONFIG).with_bus("virtual", channel).with_staleness(0.05)
    with CanInput(config) as source:
        sender = Sender(channel, frames(90, 50, 0), period=0.01, stop_after=0.15)
        sender.start()
        live = []
        assert wait_for(lambda: not live.append(source.snapshot()) and not live[-1].stale)
        assert live[-1].control.throttle == pytest.approx(0.5)
        sender.join(timeout=2)  # the sender goes silent
        assert wait_for(lambda: source.snapshot().stale, timeout=1.0)
        snap = source.snapshot()
        sender.close()
    assert snap.control == NEUTRAL
    assert all(f"no {role} frame for" in snap.warning for role in ("steering", "brake"))
    assert "timeout 50 ms" in snap.warning and "neutral" in snap.warning
    assert snap.values["throttle"] == pytest.approx(0.5)  # last values are still reported


def test_staleness_per_control_with_an_injected_clock():
    now = [0]
    receiver = CanReceiver(load_can_config(MAP_CONFIG), clock_ns=lambda: now[0])
    for message in frames(45, 20, 0):
        receiver.on_message(message.arbitration_id, message.data, 5.0)
    now[0] = 150_000_000
    # only the pedals keep coming
    pedals = frames(45, 30, 0)[1]
    receiver.on_message(pedals.arbitration_id, pedals.data, 5.15)
    assert not receiver.snapshot().stale
    now[0] = 201_000_000  # steering is now 201 ms old: past the default 200 ms
    snap = receiver.snapshot()
    assert snap.stale and snap.control == NEUTRAL
    assert snap.warning == (
        "CAN 239.74.163.2: no steering frame for 201 ms (timeout 200 ms): controls neutral"
    )


def test_garbage_frames_are_counted_never_fatal(channel):
    config = load_can_config(DBC_CONFIG).with_bus("virtual", channel)
    garbage = [
        can.Message(arbitration_id=0x100, data=b"\x01", is_extended_id=False),  # too short
        can.Message(arbitration_id=0x101, data=b"\xff\xff", is_extended_id=False),
        can.Message(arbitration_id=0x7FF, data=bytes(8), is_extended_id=False),  # not ours
        can.Message(arbitration_id=0x100, is_error_frame=True, is_extended_id=False),
    ]
    with CanInput(config) as source:
        sender = Sender(channel, [*garbage, *frames(45, 10, 0)])
        sender.start()
        assert wait_for(lambda: source.snapshot().frames == 7)
        sender.close()
        snap = source.snapshot()
    assert snap.undecodable == 3 and snap.ignored == 1 and snap.decoded == 3
    assert snap.errors_by_id == {0x100: 1, 0x101: 1, -1: 1}
    assert snap.control.steering == pytest.approx(0.1)
    assert "3 undecodable frame(s) (0x100 x1, 0x101 x1, error frames x1)" in snap.warning


def test_byte_map_short_frame_and_big_endian(tmp_path):
    path = tmp_path / "rig.toml"
    path.write_text(
        'kind = "can"\n[signals.steering]\nid = 0x10\nstart = 1\nlength = 2\nsigned = true\n'
        'byte_order = "big"\nscale = 0.001\n[signals.throttle]\nid = 0x11\nstart = 0\nlength = 1\n'
        "scale = 0.004\n"
    )
    receiver = CanReceiver(load_can_config(path))
    receiver.on_message(0x10, b"\x00\xfe\x0c", 0.0)  # 0xfe0c = -500
    receiver.on_message(0x11, b"\xfa", 0.0)
    receiver.on_message(0x10, b"\x00\x01", 0.0)  # too short: counted
    snap = receiver.snapshot()
    assert snap.control.steering == pytest.approx(-0.5)
    assert snap.control.throttle == pytest.approx(1.0)
    assert snap.undecodable == 1 and "bytes 1..2" in snap.last_error


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            'kind = "can"\n[signals.steerin]\nid = 1\nstart = 0\nlength = 1\n',
            'did you mean "steering"',
        ),
        (
            'kind = "can"\n[signals.steering]\nid = 1\nstart = 0\nlength = 1\n',
            "map at least throttle",
        ),
        (
            'kind = "can"\n[signals.steering]\nid = 1\nstart = 0\nlenght = 1\n'
            "[signals.throttle]\nid = 2\nstart = 0\nlength = 1\n",
            'did you mean "length"',
        ),
        (
            'kind = "can"\n[signals.steering]\nid = 1\nstart = 62\nlength = 4\n'
            "[signals.throttle]\nid = 2\nstart = 0\nlength = 1\n",
            "within a frame",
        ),
        (
            'kind = "can"\n[signals.steering]\nmessage = "STEERING"\nsignal = "Angle"\n'
            "[signals.throttle]\nid = 2\nstart = 0\nlength = 1\n",
            r"need a \[dbc\]",
        ),
        ('kind = "cna"\n', 'kind must be "can"'),
        (
            'kind = "can"\n[signals.steering]\nid = 1\nstart = 0\nlength = 1\n'
            'gears = { 1 = "reverse" }\n[signals.throttle]\nid = 2\nstart = 0\nlength = 1\n',
            r"belongs in \[signals.gear\]",
        ),
        (
            'kind = "can"\n[signals.steering]\nid = 1\nstart = 0\nlength = 1\n'
            "[signals.throttle]\nid = 2\nstart = 0\nlength = 1\n"
            '[signals.gear]\nid = 3\nstart = 0\nlength = 1\ngears = { 1 = "revers" }\n',
            r'did you mean "reverse"',
        ),
        (
            'kind = "can"\n[signals.steering]\nid = 1\nstart = 0\nlength = 1\nleft = -5\n'
            "[signals.throttle]\nid = 2\nstart = 0\nlength = 1\n",
            "needs left and right",
        ),
        (
            'kind = "can"\n[bus]\ndata_bitrate = 2000000\nfd = false\n'
            "[signals.steering]\nid = 1\nstart = 0\nlength = 1\n"
            "[signals.throttle]\nid = 2\nstart = 0\nlength = 1\n",
            "data_bitrate is for CAN FD",
        ),
    ],
)
def test_config_errors(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_can_config(path)


def test_dbc_name_errors_suggest(tmp_path):
    path = tmp_path / "bad.toml"
    dbc = (DBC_CONFIG.parent / "example-vehicle.dbc").as_posix()
    path.write_text(
        f'kind = "can"\n[dbc]\nfile = "{dbc}"\n[signals.steering]\nmessage = "STEERING"\n'
        'signal = "SteeringAngel"\n[signals.throttle]\nmessage = "PEDAL"\nsignal = "Throttle"\n'
    )
    with pytest.raises(
        ConfigError, match=r'no signal .SteeringAngel. \(did you mean "SteeringAngle"'
    ):
        load_can_config(path)


def test_unknown_interface_is_a_device_error():
    with pytest.raises(
        DeviceError, match=r"unknown CAN interface 'virtul'.*did you mean \"virtual\""
    ):
        open_bus(BusOptions(interface="virtul", channel="x"))
