"""CAN input as real vehicles send it, with DBCs written here: multiplexed messages, several
and non-strict DBCs, messages by name or id, big-endian signed scaled signals, CAN FD, gear
choices, per-control staleness, steering calibration, bus options and missing drivers."""

import threading
import time

import can
import cantools
import pytest
from can_helpers import Sender, virtual_channel, wait_for

from peg_studio.cli import main
from peg_studio.commands.can_monitor import calibrate_steering
from peg_studio.errors import ConfigError, DeviceError
from peg_studio.input.can_source import (
    BusOptions,
    CanInput,
    CanReceiver,
    load_can_config,
    open_bus,
)
from peg_studio.input.control import NEUTRAL

HEAD = 'VERSION ""\nNS_ :\nBS_:\nBU_: ECU\n'
MULTIPLEXED = HEAD + (
    "BO_ 512 VEHICLE: 8 ECU\n"
    ' SG_ Page M : 0|8@1+ (1,0) [0|255] "" ECU\n'
    ' SG_ Steer m0 : 8|16@1- (0.1,0) [-780|780] "deg" ECU\n'
    ' SG_ Accel m1 : 8|8@1+ (0.4,0) [0|100] "%" ECU\n'
    ' SG_ Brake m1 : 16|8@1+ (0.4,0) [0|100] "%" ECU\n'
)
MOTOROLA = HEAD + (
    "BO_ 768 CHASSIS: 8 ECU\n"
    ' SG_ WheelAngle : 7|16@0- (0.05,-10) [-1000|1000] "deg" ECU\n'
    ' SG_ Pedal : 23|12@0+ (0.025,-2.5) [0|100] "%" ECU\n'
    ' SG_ Selector : 35|4@0+ (1,0) [0|15] "" ECU\n'
    'VAL_ 768 Selector 0 "P" 1 "R" 2 "N" 3 "D" ;\n'
)
OVERLAPPING = HEAD + (
    "BO_ 769 PEDALS: 8 ECU\n"
    ' SG_ Throttle : 0|16@1+ (0.001,0) [0|1] "" ECU\n'
    ' SG_ ThrottleLow : 8|16@1+ (1,0) [0|0] "" ECU\n'
)
CAN_FD = HEAD + (
    "BO_ 496 FD_STEER: 64 ECU\n"
    ' SG_ Angle : 400|16@1- (0.1,0) [-800|800] "deg" ECU\n'
    ' SG_ Pedal : 496|8@1+ (0.5,0) [0|100] "%" ECU\n'
    'BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN","reserved","reserved",'
    '"reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved",'
    '"reserved","reserved","StandardCAN_FD","ExtendedCAN_FD";\n'
    'BA_DEF_DEF_ "VFrameFormat" "StandardCAN";\n'
    'BA_ "VFrameFormat" BO_ 496 14;\n'
)


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def config_file(tmp_path, body, channel="unused", bus=""):
    return write(
        tmp_path,
        "rig.toml",
        f'kind = "can"\n[bus]\ninterface = "virtual"\nchannel = "{channel}"\n{bus}\n{body}',
    )


def test_a_multiplexed_message_never_stops_the_decoding(tmp_path):
    """Frames of every multiplexer value and one the DBC does not know, through a Notifier."""
    write(tmp_path, "mux.dbc", MULTIPLEXED)
    channel = virtual_channel()
    path = config_file(
        tmp_path,
        '[dbc]\nfile = "mux.dbc"\n'
        '[signals.steering]\nmessage = "VEHICLE"\nsignal = "Steer"\nleft = -780\nright = 780\n'
        '[signals.throttle]\nmessage = "VEHICLE"\nsignal = "Accel"\nscale = 0.01\n'
        '[signals.brake]\nmessage = "VEHICLE"\nsignal = "Brake"\nscale = 0.01\n',
        channel,
    )
    message = cantools.database.load_file(str(tmp_path / "mux.dbc")).get_message_by_name("VEHICLE")

    def frame(values):
        return can.Message(arbitration_id=512, data=message.encode(values), is_extended_id=False)

    unknown_page = can.Message(arbitration_id=512, data=bytes([7, 1, 2, 0, 0, 0, 0, 0]))
    sent = [
        frame({"Page": 1, "Accel": 40, "Brake": 20}),
        frame({"Page": 0, "Steer": 390}),
        unknown_page,
        unknown_page,
        frame({"Page": 1, "Accel": 80, "Brake": 0}),
        frame({"Page": 0, "Steer": -195}),
    ]
    with CanInput(load_can_config(path)) as source, Sender(channel, sent):
        assert wait_for(lambda: source.snapshot().frames == len(sent))
        snap = source.snapshot()
    assert snap.decoded == 4 and snap.undecodable == 2
    assert snap.errors_by_id == {512: 2}
    assert "multiplexer Page = 7 is none of the DBC's (0, 1)" in snap.last_error
    assert snap.control.steering == pytest.approx(-0.25)
    assert snap.control.throttle == pytest.approx(0.8) and snap.control.brake == 0.0
    assert "2 undecodable frame(s) (0x200 x2)" in snap.warning


def test_several_dbcs_messages_by_name_or_by_id(tmp_path):
    write(tmp_path, "chassis.dbc", MOTOROLA)
    write(tmp_path, "mux.dbc", MULTIPLEXED)
    # the same frame id in two files (two buses of the car): an id alone is ambiguous
    write(
        tmp_path, "body.dbc", HEAD + 'BO_ 768 DOORS: 1 ECU\n SG_ Open : 0|8@1+ (1,0) [0|1] "" ECU\n'
    )
    files = '[dbc]\nfiles = ["chassis.dbc", "mux.dbc", "body.dbc"]\n'
    steering = '[signals.steering]\nid = 0x300\nsignal = "WheelAngle"\n'
    throttle = '[signals.throttle]\nmessage = "VEHICLE"\nsignal = "Accel"\n'
    with pytest.raises(
        ConfigError,
        match=r'ambiguous \(CHASSIS in chassis.dbc, DOORS in body.dbc\); add dbc = "FILE.dbc"',
    ):
        load_can_config(config_file(tmp_path, files + steering + throttle))
    steering += 'dbc = "chassis.dbc"\n'
    config = load_can_config(config_file(tmp_path, files + steering + throttle))
    assert [p.name for p in config.dbc_paths] == ["chassis.dbc", "mux.dbc", "body.dbc"]
    assert config.controls["steering"].source.message == "CHASSIS"
    assert config.controls["throttle"].arbitration_id == 512
    with pytest.raises(ConfigError, match=r"dbc = 'chasis.dbc' is not one of"):
        load_can_config(
            config_file(tmp_path, files + steering.replace("chassis.dbc", "chasis.dbc") + throttle)
        )


def test_non_strict_loading(tmp_path):
    write(tmp_path, "pedals.dbc", OVERLAPPING)
    body = (
        "[signals.steering]\nid = 1\nstart = 0\nlength = 1\n"
        '[signals.throttle]\nmessage = "PEDALS"\nsignal = "Throttle"\n'
    )
    with pytest.raises(
        ConfigError, match=r"overlapping.*strict = false in \[dbc\] loads it anyway"
    ):
        load_can_config(config_file(tmp_path, '[dbc]\nfile = "pedals.dbc"\n' + body))
    config = load_can_config(
        config_file(tmp_path, '[dbc]\nfile = "pedals.dbc"\nstrict = false\n' + body)
    )
    receiver = CanReceiver(config)
    receiver.on_message(0x301, (750).to_bytes(2, "little") + bytes(6), 0.0)
    receiver.on_message(1, b"\x00", 0.0)
    assert receiver.snapshot().control.throttle == pytest.approx(0.75)


def test_big_endian_signed_scaled_offset_signals_and_gear_choices(tmp_path):
    write(tmp_path, "chassis.dbc", MOTOROLA)
    body = (
        '[dbc]\nfile = "chassis.dbc"\n'
        '[signals.steering]\nmessage = "CHASSIS"\nsignal = "WheelAngle"\n'
        "centre = -10\nleft = 490\nright = -510\n"  # positive angle is the left: locks say so
        '[signals.throttle]\nmessage = "CHASSIS"\nsignal = "Pedal"\nscale = 0.01\n'
        '[signals.gear]\nmessage = "CHASSIS"\nsignal = "Selector"\n'
        'gears = { P = "park", R = "reverse", N = "neutral" }\n'
    )
    path = config_file(tmp_path, body)
    message = cantools.database.load_string(MOTOROLA).get_message_by_name("CHASSIS")
    receiver = CanReceiver(load_can_config(path))

    def drive(angle, pedal, selector):
        data = message.encode({"WheelAngle": angle, "Pedal": pedal, "Selector": selector})
        receiver.on_message(0x300, data, 0.0)
        return receiver.snapshot()

    snap = drive(-260.0, 60.0, 3)  # "D"
    assert snap.values["steering"] == pytest.approx(-260.0)  # what the bus said, in degrees
    assert snap.control.steering == pytest.approx(0.5)  # halfway to the right lock
    assert snap.control.throttle == pytest.approx(0.6) and snap.control.gear == 1
    assert drive(240.0, 60.0, 1).control.steering == pytest.approx(-0.5)
    reverse = drive(-10.0, 30.0, 1)
    assert (reverse.control.gear, reverse.control.throttle, reverse.gear_mode) == (
        -1,
        0.3,
        "reverse",
    )
    neutral = drive(0.0, 80.0, 2)
    assert neutral.control.throttle == 0.0 and neutral.control.gear == 1  # N is not forward
    park = drive(0.0, 80.0, 0)
    assert (park.control.throttle, park.control.brake, park.to_raw()["gear_mode"]) == (
        0.0,
        1.0,
        "park",
    )
    with pytest.raises(ConfigError, match=r"gears key .Drive. is neither .* choices: P, R, N, D"):
        load_can_config(config_file(tmp_path, body.replace("N =", "Drive =")))


def test_can_fd_frames_on_an_fd_bus(tmp_path):
    write(tmp_path, "fd.dbc", CAN_FD)
    channel = virtual_channel()
    path = config_file(
        tmp_path,
        '[dbc]\nfile = "fd.dbc"\n'
        '[signals.steering]\nmessage = "FD_STEER"\nsignal = "Angle"\nscale = 0.00125\n'
        "[signals.throttle]\nid = 0x1F0\nstart = 62\nlength = 1\nscale = 0.005\n",
        channel,
        bus="fd = true\ndata_bitrate = 2000000\nbitrate = 500000\n",
    )
    config = load_can_config(path)
    assert config.bus.kwargs() == {"interface": "virtual", "channel": channel, "fd": True}
    message = config.databases[0].get_message_by_name("FD_STEER")
    assert message.is_fd and message.length == 64
    data = message.encode({"Angle": -400.0, "Pedal": 50.0})
    fd_frame = can.Message(
        arbitration_id=0x1F0, data=data, is_fd=True, bitrate_switch=True, is_extended_id=False
    )
    with CanInput(config) as source, Sender(channel, [fd_frame]):
        assert wait_for(lambda: source.snapshot().decoded == 1)
        snap = source.snapshot()
    assert snap.control.steering == pytest.approx(-0.5)
    assert snap.control.throttle == pytest.approx(0.5)  # byte 62 holds the pedal, 0.5 % per bit


def test_each_control_has_its_own_timeout(tmp_path):
    """A 1 Hz brake message must not zero the steering; a steering that stops still does."""
    path = config_file(
        tmp_path,
        "[signals.steering]\nid = 0x10\nstart = 0\nlength = 1\nsigned = true\nscale = 0.01\n"
        "[signals.throttle]\nid = 0x11\nstart = 0\nlength = 1\nscale = 0.01\n"
        "[signals.brake]\nid = 0x12\nstart = 0\nlength = 1\nscale = 0.01\nstaleness_ms = 1500\n",
    )
    now = [0]
    receiver = CanReceiver(load_can_config(path), clock_ns=lambda: now[0])
    receiver.on_message(0x12, bytes([20]), 0.0)  # the brake, once a second
    for tick in range(1, 10):  # 900 ms of steering and throttle at 10 ms
        now[0] = tick * 100_000_000
        receiver.on_message(0x10, bytes([50]), 0.0)
        receiver.on_message(0x11, bytes([30]), 0.0)
        snap = receiver.snapshot()
        assert not snap.stale, snap.warning
    assert snap.control.steering == pytest.approx(0.5) and snap.control.brake == pytest.approx(0.2)
    now[0] = 1_400_000_000  # steering 500 ms old (timeout 200), the brake 1400 ms (1500)
    snap = receiver.snapshot()
    assert snap.stale and snap.control == NEUTRAL and snap.stale_roles == ("steering", "throttle")
    assert "no steering frame for 500 ms (timeout 200 ms)" in snap.warning
    assert "brake" not in snap.warning


def test_steering_calibration_saves_the_locks_into_the_input_file(tmp_path):
    channel = virtual_channel()
    path = config_file(
        tmp_path,
        "# the rig's wheel\n[signals.steering]  # the wheel angle\nid = 0x10\nstart = 0\n"
        "length = 2\nsigned = true\nscale = 0.1  # degrees\n"
        "[signals.throttle]\nid = 0x11\nstart = 0\nlength = 1\n",
        channel,
    )
    angle = [12]  # the wheel rests a little off the sensor's zero

    def wheel():
        bus = can.Bus(interface="virtual", channel=channel)
        while not stop.wait(0.01):
            raw = round(angle[0] * 10).to_bytes(2, "little", signed=True)
            bus.send(can.Message(arbitration_id=0x10, data=raw, is_extended_id=False))
        bus.shutdown()

    def person():  # each step: the wheel moves through its positions, then Enter
        for position in next(moves):
            angle[0] = position
            time.sleep(0.1)

    moves = iter([[12], [-300, -470, -200], [200, 452]])  # per step: centred, left, right
    stop = threading.Event()
    thread = threading.Thread(target=wheel, daemon=True)
    thread.start()
    said = []
    try:
        with CanInput(load_can_config(path)) as source:
            found = calibrate_steering(source, path, person, said.append)
    finally:
        stop.set()
        thread.join(timeout=2)
    assert found == pytest.approx({"centre": 12, "left": -470, "right": 452})
    text = path.read_text()
    assert "# the rig's wheel" in text and "scale = 0.1  # degrees" in text
    locks = load_can_config(path).controls["steering"].locks
    assert (locks.centre, locks.left, locks.right) == pytest.approx((12, -470, 452))
    assert locks.normalize(452) == 1 and locks.normalize(-470) == -1 and locks.normalize(12) == 0
    assert said[-1].startswith(f"Saved to {path}")


def test_bus_options_reach_python_can(tmp_path):
    path = config_file(
        tmp_path,
        "[signals.steering]\nid = 0x10\nstart = 0\nlength = 1\n"
        "[signals.throttle]\nid = 0x11\nstart = 0\nlength = 1\n",
        "filtered",
        bus="receive_own_messages = true\nrx_queue_size = 500\n"
        "filters = [{ id = 0x10, mask = 0x7F0 }]\n",
    )
    options = load_can_config(path).bus
    assert options.kwargs() == {
        "interface": "virtual",
        "channel": "filtered",
        "receive_own_messages": True,
        "can_filters": [{"can_id": 0x10, "can_mask": 0x7F0, "extended": False}],
        "rx_queue_size": 500,
    }
    bus = open_bus(options)
    try:  # the filter is python-can's: 0x11 passes the mask 0x7F0, 0x20 does not
        for can_id in (0x20, 0x11):
            bus.send(can.Message(arbitration_id=can_id, data=b"\x01", is_extended_id=False))
        assert bus.recv(1.0).arbitration_id == 0x11  # our own message, filtered
        assert bus.recv(0.05) is None
    finally:
        bus.shutdown()


@pytest.mark.parametrize(
    ("interface", "says"),
    [
        ("kvaser", "install Kvaser's CANlib driver"),
        ("pcan", "install PEAK's PCAN-Basic library"),
        ("socketcand", "needs more options (host, port): add them to [bus]"),
        ("neovi", "install python-ics"),
    ],
)
def test_a_missing_driver_is_one_line_naming_what_to_install(interface, says, capsys):
    with pytest.raises(DeviceError, match=f"CAN interface '{interface}' is not usable here"):
        open_bus(BusOptions(interface=interface, channel="0"))
    assert (
        main(["can-monitor", "--interface", interface, "--channel", "0", "--duration", "0.1"]) == 1
    )
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and says in err and "Traceback" not in err
