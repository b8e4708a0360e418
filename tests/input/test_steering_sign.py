"""One steering sign for every input: the driver's right is positive and turns the car clockwise.

Each source is taken from its device's side (a key name, an SDL axis value, a CAN frame
with the example vehicle's "+450 deg is full right lock") through the input layer's
controller into the car, which must turn clockwise seen from above (its heading, counted
counter-clockwise with y up, falls).
"""

import time
import uuid

import can
import cantools
import pytest

from peg_studio.input.calibration import Calibration
from peg_studio.input.can_source import CanInput, load_can_config
from peg_studio.input.control import ControlState
from peg_studio.input.controllers import CarController
from peg_studio.input.events import KeyPressed
from peg_studio.input.hid import STEERING, WheelReader, load_profiles
from peg_studio.input.keyboard import KeyboardControls
from peg_studio.input.keymap import load_keymap
from peg_studio.paths import DEVICES_DIR
from peg_studio.tasks import load_task
from peg_studio.worlds.car.env import CarState

DATABASE = cantools.database.load_file(str(DEVICES_DIR / "example-vehicle.dbc"))
CAN_CONFIGS = sorted(DEVICES_DIR.glob("can-example-*.toml"))


def heading_change(steering, *, gear=1, steps=20):
    """Radians the car-2d car turns (counter-clockwise > 0) driving with this steering from rest."""
    env = load_task("car-2d").make_env(layout="open", noise_std_m_s=0.0)
    env.reset(seed=0)
    car = env.unwrapped
    car.state = CarState(x=15.0, y=12.5, theta=0.0, v=0.0)
    controller = CarController(env)
    for _ in range(steps):
        env.step(controller.action(ControlState(steering, throttle=1.0, gear=gear)))
    return car.state.theta


def test_the_keyboards_right_turns_clockwise():
    keys = KeyboardControls(load_keymap())
    for key in ("up", "right"):
        keys.handle(KeyPressed(key))
    steering = [keys.tick(0.1).steering for _ in range(5)][-1]
    assert steering == 1.0
    assert heading_change(steering) < -0.1
    left = KeyboardControls(load_keymap())
    left.handle(KeyPressed("a"))
    assert [left.tick(0.1).steering for _ in range(5)][-1] == -1.0


@pytest.mark.parametrize("profile", load_profiles(), ids=lambda p: p.path.name)
def test_every_wheel_profile_reads_an_axis_turned_right_as_a_right_turn(profile):
    """SDL reports a wheel or a stick turned right as a positive axis value."""
    reader = WheelReader(profile.mapping)
    axis = profile.mapping.axes[STEERING].axis
    reader.handle_axis(axis, 1.0)
    assert reader.controls().steering == 1.0
    reader.handle_axis(axis, -1.0)
    assert reader.controls().steering == -1.0
    reader.handle_axis(axis, 0.6)
    assert heading_change(reader.controls().steering) < -0.1


def test_a_calibrated_wheel_turned_right_turns_clockwise():
    calibration = Calibration()
    rest = [(0, 0.0), (1, 1.0), (2, 1.0)]
    left_lock, right_lock = [(0, -0.9)], [(0, 0.95)]
    throttle, brake = [(1, -1.0), (1, 1.0)], [(2, -1.0), (2, 1.0)]
    for values in (rest, left_lock, right_lock, throttle, brake):
        for axis, value in values:
            calibration.feed(axis, value)
        assert calibration.confirm()
    reader = WheelReader(calibration.result())
    reader.handle_axis(0, 0.95)
    steering = reader.controls().steering
    assert steering == pytest.approx(1.0) and heading_change(steering) < -0.1


@pytest.mark.parametrize("config_path", CAN_CONFIGS, ids=lambda p: p.stem)
def test_a_can_frame_with_a_right_steering_angle_turns_clockwise(config_path):
    channel = f"peg-sign-{uuid.uuid4().hex[:8]}"
    config = load_can_config(config_path).with_bus("virtual", channel)
    steering = DATABASE.get_message_by_name("STEERING")
    pedals = DATABASE.get_message_by_name("PEDALS")
    frames = [
        can.Message(
            arbitration_id=steering.frame_id,
            data=steering.encode({"SteeringAngle": 225.0, "SteeringRate": 0, "SteeringCounter": 0}),
            is_extended_id=False,
        ),
        can.Message(
            arbitration_id=pedals.frame_id,
            data=pedals.encode({"Throttle": 60.0, "Brake": 0.0, "PedalsCounter": 0}),
            is_extended_id=False,
        ),
    ]
    sender = can.Bus(interface="virtual", channel=channel)
    try:
        with CanInput(config) as source:
            for frame in frames:
                sender.send(frame)
            deadline = time.monotonic() + 2.0
            while source.snapshot().decoded < 2 and time.monotonic() < deadline:
                time.sleep(0.005)
            steering = source.snapshot().control.steering
    finally:
        sender.shutdown()
    assert steering == pytest.approx(0.5)  # +225 deg: half the right lock
    assert heading_change(steering) < -0.1


def test_reversing_with_the_wheel_turned_right_swings_the_nose_left():
    """As in a real car backing up: the rear goes right, the nose turns counter-clockwise."""
    assert heading_change(1.0, gear=-1) > 0.1
