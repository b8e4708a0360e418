"""Driving the car in the studio as a person does: what they press, what turns on the screen.

The heading is read on screen: the car's pose through the record view's camera (the car
world is drawn with y up), so a clockwise turn is a growing angle in pixel coordinates
(y down).
"""

import math

from peg_studio.input.fake import FakeBackend, FakeJoystick
from peg_studio.session import read_session
from peg_studio.session.take import TakeState
from peg_studio.ui.record import RecordScene

STOPPING_TIME_S = 3.5
"""car-2d's promise: a released pedal brings the car to rest from 4.5 m/s within this (s)."""


class ScreenHeading:
    """A frame hook: the car's heading on screen every frame, unwrapped (radians, clockwise > 0)."""

    def __init__(self):
        self.angles = []

    def __call__(self, app):
        scene = app.stack.top
        if not isinstance(scene, RecordScene):
            return
        s, camera = scene.env.unwrapped.state, scene.view.camera
        x0, y0 = camera.to_screen(s.x, s.y)
        x1, y1 = camera.to_screen(s.x + math.cos(s.theta), s.y + math.sin(s.theta))
        angle = math.atan2(y1 - y0, x1 - x0)
        if self.angles:
            previous = self.angles[-1]
            angle = previous + (angle - previous + math.pi) % (2 * math.pi) - math.pi
        self.angles.append(angle)

    def turn_since(self, frame):
        return self.angles[-1] - self.angles[frame]


def start_take(driver, steps):
    """Open Record, play `steps` (the first throttle starts the take), watch the heading."""
    driver.play([{"key": "r", "after": 2}, *steps])
    driver.settle()  # the take's file opens in a job
    recording = driver.scene.recording
    assert recording.status is TakeState.RECORDING
    heading = ScreenHeading()
    driver.app.frame_before.append(heading)
    return recording, heading


def save(driver, recording):
    driver.play([{"key": "return", "after": 2}])
    assert recording.status is TakeState.SAVED
    driver.settle()
    return read_session(recording.take.path)


def test_right_held_while_driving_forward_turns_the_car_clockwise_on_screen(studio):
    driver = studio("car-2d")
    recording, heading = start_take(driver, [{"hold": "up", "frames": 12, "after": 2}])
    driver.play([{"hold": "up", "frames": 60}], tail_frames=0)  # get going, straight
    straight = len(heading.angles) - 1
    assert abs(heading.turn_since(0)) < 0.1
    driver.play([{"hold": "up", "frames": 60}, {"hold": "right", "frames": 60}], tail_frames=0)
    assert heading.turn_since(straight) > 0.5, "Right turned the car counter-clockwise on screen"
    session = save(driver, recording)
    steering = [raw["steering"] for raw in session.raw]
    assert max(steering) > 0.9 and min(steering) >= 0  # a right turn, as the steering bar shows


def test_a_fake_wheel_turned_right_turns_the_car_clockwise_on_screen(studio):
    driver = studio("car-2d", input_spec="wheel", backend=FakeBackend(FakeJoystick()))
    driver.play([{"key": "r", "after": 2}, {"device": "added", "after": 2}])
    axes = driver.scene.source.connection.reader.mapping.axes
    pedal = {"axis": axes["throttle"].axis, "value": axes["throttle"].active_end}
    recording, heading = start_take(driver, [{**pedal, "after": 2}])
    driver.play([{**pedal, "after": 40}], tail_frames=0)  # get going, straight
    straight = len(heading.angles) - 1
    # SDL reports a wheel (or a stick) turned right as a positive axis value
    driver.play([{"axis": axes["steering"].axis, "value": 1.0}], tail_frames=60)
    assert heading.turn_since(straight) > 0.5, "the wheel turned right, the car turned left"
    session = save(driver, recording)
    assert session.raw[-1]["steering"] == 1.0


def test_a_released_throttle_brings_the_car_to_rest_within_seconds(studio):
    driver = studio("car-2d")
    recording, _ = start_take(driver, [{"hold": "up", "frames": 12, "after": 2}])
    # 3.5 s of throttle, bending right along the bottom of the workspace, clear of the box
    driver.play(
        [{"hold": "up", "frames": 210}, {"hold": "right", "frames": 40, "after": 70}],
        tail_frames=0,
    )
    car = driver.scene.env.unwrapped
    assert car.state.v > 4.5
    driver.play([{"wait": "jobs"}], tail_frames=round(STOPPING_TIME_S * 60))
    assert car.state.v == 0.0 and car.event is None
    assert recording.status is TakeState.RECORDING
    resting = (car.state.x, car.state.y)
    driver.play([{"wait": "jobs"}], tail_frames=30)
    assert car.state.v == 0.0 and math.dist((car.state.x, car.state.y), resting) < 0.1  # noise
    session = save(driver, recording)
    assert session.signals["v"][-1] == 0.0
