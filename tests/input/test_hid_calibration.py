"""Profiles, matching, saved calibration, the calibration state machine and hot-plug,
with a fake joystick behind the device interface."""

import tomllib

import pytest

from peg_studio.errors import ConfigError
from peg_studio.input.calibration import Calibration, Step
from peg_studio.input.can_source import load_can_config
from peg_studio.input.config_files import device_files
from peg_studio.input.events import (
    AxisMoved,
    DeviceAdded,
    DeviceRemoved,
    JoyButtonPressed,
    JoyButtonReleased,
    KeyPressed,
)
from peg_studio.input.fake import G29_GUID, FakeJoystick
from peg_studio.input.hid import (
    AxisMapping,
    WheelReader,
    load_calibration,
    load_profile,
    load_profiles,
    mapping_for,
    match_profile,
    save_calibration,
    usb_id_from_guid,
)
from peg_studio.input.hotplug import CONNECTED, RECONNECTED, REMOVED, WheelConnection
from peg_studio.input.keymap import load_keymap
from peg_studio.paths import DEVICES_DIR

GAMEPAD_GUID = "030000005e0400008e02000014010000"  # an Xbox 360 pad
UNKNOWN_GUID = "03000000aaaa0000bbbb000001000000"


@pytest.mark.parametrize("path", sorted(DEVICES_DIR.glob("*.toml")), ids=lambda p: p.name)
def test_every_device_file_loads(path):
    kind = tomllib.loads(path.read_text())["kind"]
    if kind == "profile":
        profile = load_profile(path)
        assert {"steering", "throttle"} <= set(profile.mapping.axes)
    elif kind == "keymap":
        assert load_keymap(path).keys_for("throttle")
    else:
        assert kind == "can"
        config = load_can_config(path)
        assert {"steering", "throttle", "brake", "gear"} <= set(config.controls)


def test_bundled_profiles():
    profiles = load_profiles()
    names = {p.path.name for p in profiles}
    assert {"logitech-g29.toml", "logitech-g29-alt.toml", "gamepad.toml", "fallback.toml"} <= names
    assert sum(p.fallback for p in profiles) == 1
    assert [p.name for p in device_files("can")] == ["can-example-dbc.toml", "can-example-map.toml"]
    assert [p.name for p in device_files("keymap")] == ["keyboard.toml"]


def test_usb_id_from_sdl_guid():
    assert usb_id_from_guid(G29_GUID) == "046d:c24f"
    assert usb_id_from_guid("0300f00d6d0400004fc2000011010000") == "046d:c24f"  # with a name CRC
    assert usb_id_from_guid("05000000446576696365204e616d6500") is None  # name-hash GUID
    assert usb_id_from_guid("xyz") is None


@pytest.mark.parametrize(
    ("guid", "name", "platform", "expected"),
    [
        (G29_GUID, "Logitech G29 Driving Force Racing Wheel", "linux", "logitech-g29.toml"),
        (G29_GUID, "Logitech G29 Driving Force Racing Wheel", "win32", "logitech-g29-alt.toml"),
        (UNKNOWN_GUID, "G29 clone", "linux", "logitech-g29.toml"),  # by name
        (GAMEPAD_GUID, "Xbox 360 Controller", "linux", "gamepad.toml"),
        (UNKNOWN_GUID, "Thrustmaster Pedals", "linux", "fallback.toml"),
    ],
)
def test_profile_matching(guid, name, platform, expected):
    assert match_profile(guid, name, load_profiles(), platform).path.name == expected


def test_g29_pedals_read_inverted_with_deadzone():
    g29 = match_profile(G29_GUID, "G29", load_profiles(), "linux").mapping
    reader = WheelReader(g29)
    # First-motion rule: SDL reports 0.0 for untouched axes; that must not read half pressed.
    assert reader.controls().throttle == 0.0 and reader.controls().brake == 0.0
    reader.handle_axis(2, 1.0)
    assert reader.controls().throttle == 0.0  # +1 is released
    reader.handle_axis(2, -1.0)
    assert reader.controls().throttle == 1.0  # -1 is fully pressed
    reader.handle_axis(2, 0.0)
    assert reader.controls().throttle == pytest.approx((0.5 - 0.05) / 0.95)
    reader.handle_axis(2, 0.95)  # 2.5% pressed: inside the 5% rest dead-zone
    assert reader.controls().throttle == 0.0
    reader.handle_axis(0, -0.5)
    assert reader.controls().steering == pytest.approx(-(0.5 - 0.01) / 0.99)
    assert reader.controls().brake == 0.0  # the brake still has not moved


def test_wheel_buttons_are_edge_triggered_and_select_gear():
    reader = WheelReader(match_profile(G29_GUID, "G29", load_profiles(), "linux").mapping)
    reader.handle_button(9, True)  # options -> record
    reader.handle_button(5, True)  # left paddle -> reverse
    first = reader.controls()
    assert first.buttons == {"record"} and first.gear == -1
    assert reader.controls().buttons == frozenset()
    reader.handle_button(4, True)
    assert reader.controls().gear == 1


def test_unknown_names_in_a_profile_suggest_the_right_one(tmp_path):
    path = tmp_path / "wheel.toml"
    path.write_text('kind = "profile"\nname = "x"\n[axes.steerng]\naxis = 0\n')
    with pytest.raises(ConfigError, match=r'did you mean "steering"'):
        load_profile(path)
    path.write_text(
        'kind = "profile"\nname = "x"\n[axes.steering]\naxis = 0\n[buttons]\nrecrd = 1\n'
    )
    with pytest.raises(ConfigError, match=r'did you mean "record"'):
        load_profile(path)


def _calibrate(cal, steer_axis, throttle_axis, brake_axis, *, inverted=True, jitter=0.02):
    """Drive the state machine like a person would, with rest jitter on every axis."""
    rest = 1.0 if inverted else -1.0
    press = -rest
    for value in (jitter, -jitter, 0.0):
        cal.feed(steer_axis, value)
    for axis in (throttle_axis, brake_axis):
        for value in (rest, rest - jitter * 2):
            cal.feed(axis, value)
    assert cal.confirm() and cal.step is Step.STEER_LEFT
    assert not cal.confirm()  # nothing moved yet
    assert "Not enough movement" in cal.message
    for value in (-0.3, -0.8, -0.97, -0.9):
        cal.feed(steer_axis, value)
    assert cal.confirm() and cal.step is Step.STEER_RIGHT
    for value in (-0.2, 0.4, 0.96, 0.5):
        cal.feed(steer_axis, value)
    assert cal.confirm() and cal.step is Step.THROTTLE
    for value in (rest * 0.9, 0.0, press * 0.98, 0.1, rest):
        cal.feed(throttle_axis, value)
    cal.feed(steer_axis, 0.02)  # a little steering while pressing the pedal
    assert cal.confirm() and cal.step is Step.BRAKE
    for value in (rest * 0.95, press * 0.99, rest):
        cal.feed(brake_axis, value)
    assert cal.confirm() and cal.done
    return cal.result()


def test_calibration_finds_axes_ranges_inversion_and_deadzones():
    mapping = _calibrate(Calibration(), steer_axis=0, throttle_axis=1, brake_axis=2)
    steering, throttle, brake = (mapping.axes[r] for r in ("steering", "throttle", "brake"))
    assert (steering.axis, throttle.axis, brake.axis) == (0, 1, 2)
    assert steering.rest_end == -0.97 and steering.active_end == 0.96
    assert throttle.inverted and brake.inverted
    assert throttle.rest_end == 1.0 and throttle.active_end == pytest.approx(-0.98)
    # dead-zones: at least the minimum, wider where the axis jittered at rest
    assert steering.deadzone == pytest.approx(2 * 0.04 / 0.965)
    assert throttle.deadzone == pytest.approx(2 * 0.04 / 1.98)
    quiet = _calibrate(Calibration(), steer_axis=0, throttle_axis=1, brake_axis=2, jitter=0.001)
    assert quiet.axes["steering"].deadzone == 0.02  # never below the minimum
    reader = WheelReader(mapping)
    for axis, value in ((0, 0.96), (1, -0.98), (2, 1.0)):
        reader.handle_axis(axis, value)
    controls = reader.controls()
    assert controls.steering == 1.0 and controls.throttle == 1.0 and controls.brake == 0.0


def test_calibration_detects_non_inverted_pedals_in_another_layout():
    mapping = _calibrate(Calibration(), steer_axis=0, throttle_axis=5, brake_axis=2, inverted=False)
    assert mapping.axes["throttle"].axis == 5 and not mapping.axes["throttle"].inverted
    assert mapping.axes["brake"].axis == 2 and not mapping.axes["brake"].inverted


def test_calibration_keeps_profile_buttons_and_restarts():
    base = match_profile(G29_GUID, "G29", load_profiles(), "linux").mapping
    cal = Calibration(base=base)
    with pytest.raises(ValueError, match="not finished"):
        cal.result()
    cal.confirm()
    cal.restart()
    assert cal.step is Step.REST
    mapping = _calibrate(cal, steer_axis=0, throttle_axis=1, brake_axis=2)
    assert mapping.buttons == base.buttons
    # the profile's clutch (axis 1) collides with the calibrated throttle and is dropped
    assert "clutch" not in mapping.axes


def test_calibration_saved_per_guid_wins_over_profile(tmp_path):
    assert load_calibration(G29_GUID, tmp_path) is None
    mapping = _calibrate(Calibration(), steer_axis=0, throttle_axis=1, brake_axis=2)
    path = save_calibration(G29_GUID, "G29", mapping, tmp_path)
    assert path.parent == tmp_path / "devices"
    loaded = load_calibration(G29_GUID.upper(), tmp_path)
    assert loaded == mapping
    assert mapping_for(G29_GUID, "G29", [], config_dir=tmp_path) == mapping
    other = mapping_for(UNKNOWN_GUID, "pedals", load_profiles(), config_dir=tmp_path)
    assert other.source == "profile:Generic joystick"
    path.write_text("{not json")
    with pytest.raises(ConfigError, match="calibrate again"):
        load_calibration(G29_GUID, tmp_path)


def test_saved_calibration_is_used_through_the_environment_config_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("PEG_STUDIO_CONFIG", str(tmp_path))
    mapping = WheelReader(match_profile(G29_GUID, "G29", load_profiles(), "linux").mapping).mapping
    save_calibration(G29_GUID, "G29", mapping)
    assert (tmp_path / "devices" / f"{G29_GUID}.json").exists()
    assert load_calibration(G29_GUID) == mapping


def test_axis_mapping_steering_centre_and_deadzone():
    axis = AxisMapping(0, -0.8, 0.8, 0.1)
    assert axis.steering(0.0) == 0.0
    assert axis.steering(0.05) == 0.0
    assert axis.steering(0.8) == 1.0 and axis.steering(1.0) == 1.0
    assert axis.steering(-0.44) == pytest.approx(-0.5)


def _connection(**kwargs):
    profiles = load_profiles()
    return WheelConnection(
        lambda device: match_profile(device.guid, device.name, profiles, "linux").mapping, **kwargs
    )


def test_hotplug_removal_pauses_and_replug_resumes_with_same_mapping():
    connection = _connection()
    wheel = FakeJoystick(instance_id=0)
    notice = connection.handle(DeviceAdded(0, wheel))
    assert notice.kind == CONNECTED and notice.resume
    mapping = connection.reader.mapping
    connection.handle(AxisMoved(0, 2, -1.0))
    assert connection.reader.controls().throttle == 1.0
    notice = connection.handle(DeviceRemoved(0))
    assert notice.kind == REMOVED and notice.pause and "paused" in notice.message
    assert not connection.connected
    connection.handle(AxisMoved(0, 2, 1.0))  # stale events of the gone device are ignored
    # another device appearing does not take over
    pad = FakeJoystick(guid=GAMEPAD_GUID, name="Xbox 360 Controller", instance_id=1)
    assert connection.handle(DeviceAdded(0, pad)).kind == "added"
    assert not connection.connected
    # the same wheel comes back with a new instance id
    notice = connection.handle(DeviceAdded(1, FakeJoystick(instance_id=2)))
    assert notice.kind == RECONNECTED and notice.resume
    assert connection.reader.mapping is mapping
    assert connection.reader.controls().throttle == 0.0  # first-motion rule applies again
    connection.handle(AxisMoved(2, 2, -1.0))
    connection.handle(JoyButtonPressed(2, 9))
    connection.handle(JoyButtonReleased(2, 9))
    connection.handle(KeyPressed("a"))  # not a device event
    controls = connection.reader.controls()
    assert controls.throttle == 1.0 and controls.buttons == {"record"}


def test_hotplug_wanted_guid_and_failed_open():
    connection = _connection(wanted_guid=GAMEPAD_GUID.upper())
    assert connection.handle(DeviceAdded(0, FakeJoystick())).kind == "added"
    assert not connection.connected
    assert connection.handle(DeviceAdded(1, None, "no permission")).kind == "failed"
    pad = FakeJoystick(guid=GAMEPAD_GUID, name="Xbox 360 Controller", instance_id=1)
    assert connection.handle(DeviceAdded(1, pad)).kind == CONNECTED
    assert connection.reader.mapping.source == "profile:Gamepad (left stick, triggers)"
    assert connection.handle(DeviceRemoved(7)).kind == "ignored"
