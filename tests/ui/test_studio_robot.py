"""Driving the robot in the studio with the keyboard, as a person does: Up drives it
forward, Right turns it clockwise, Down backs it up; the take is recorded and scored."""

import numpy as np

from peg_studio.learn.scoring import graph_scores
from peg_studio.session import read_session
from peg_studio.session.take import TakeState
from peg_studio.tasks import load_task


def test_keyboard_teleoperation_is_recorded_and_scored(studio):
    driver = studio("mobile-robot")
    driver.play([{"key": "r", "after": 2}, {"hold": "up", "frames": 12, "after": 2}])
    driver.settle()  # the take's file opens in a job
    recording = driver.scene.recording
    assert recording.status is TakeState.RECORDING
    # at most 0.5 m forward, a turn on the spot, back: the start is 1 m clear of everything
    for key in ("up", "right", "down"):
        driver.play([{"hold": key, "frames": 60}], tail_frames=0)
    driver.play([{"key": "return", "after": 2}])
    assert recording.status is TakeState.SAVED
    driver.settle()
    session = read_session(recording.take.path)
    v, omega = session.signals["v"], session.signals["omega"]
    assert v.max() == 0.5 and v.min() < -0.3  # Up at the MiR100's top speed, Down backs up
    assert omega.min() < -0.5 and omega.max() <= 0.0  # Right: clockwise
    assert {raw["gear"] for raw in session.raw} == {1}
    assert np.all(session.signals["power"] <= 33.0 + 1e-9)
    table = graph_scores([session], load_task("mobile-robot"), "manual")
    assert len(table.scores) == 1 and np.isfinite(table.scores[0])
