"""A take stopped before its episode ended is marked incomplete, unranked, and not replayed."""

from peg_studio.session import read_session
from peg_studio.session.take import TakeState


def test_a_parked_car_stopped_after_a_second_is_incomplete_everywhere(studio):
    driver = studio("car-2d")
    # a touch of throttle starts the take; a second later the driver stops and saves it
    driver.play([{"key": "r", "after": 2}, {"hold": "up", "frames": 12, "after": 2}])
    driver.settle()
    recording = driver.scene.recording
    assert recording.status is TakeState.RECORDING
    driver.play([{"key": "return", "after": 50}])
    driver.settle()
    assert recording.status is TakeState.SAVED
    saved = read_session(recording.take.path)
    assert saved.outcome == "stopped" and saved.episode_over is False and saved.incomplete

    driver.play([{"key": "escape"}, {"key": "escape", "after": 2}])  # the summary, then Record
    driver.settle()
    home = driver.scene
    (row,) = [row for row in home.table.rows if row["entry"].path == saved.path]
    assert row["outcome"] == "incomplete (stopped)" and row["rank"] is None
    ranked = [row for row in home.table.rows if row["rank"] is not None]
    assert ranked and all(row["outcome"] != "incomplete (stopped)" for row in ranked)
    assert home.table.columns[-2].title == "Score (DAG)"

    driver.play([{"key": "v"}, {"wait": "jobs"}])
    review = driver.scene
    (row,) = [row for row in review.table.rows if row["entry"].path == saved.path]
    assert row["outcome"] == "incomplete (stopped)" and row["rank"] is None
    assert row["score"] is not None  # scored with the same weights, for comparison
    driver.play([{"key": "escape"}, {"key": "y", "after": 2}, {"wait": "jobs"}])
    replay = driver.scene
    assert replay.name == "replay"
    # the only take by a person is incomplete: the best complete demonstration plays instead
    assert replay.demo_entry is not None and replay.demo_entry.path != saved.path
    assert not replay.demo_entry.incomplete
