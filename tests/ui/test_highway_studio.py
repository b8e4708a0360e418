"""The highway in the studio, headless: a keyboard drive recorded with its HUD, scored,
reviewed and graphed. Training a highway policy on the learned reward is
tests/worlds/test_registry.py's, training one from the Train screen and replaying it
tests/ui/test_highway_train_screen.py's."""

from peg_studio.session import read_session
from peg_studio.session.take import TakeState
from peg_studio.ui.graph import GraphScene
from peg_studio.ui.home import HomeScene
from peg_studio.ui.review import ReviewScene


def test_a_keyboard_drive_is_recorded_scored_reviewed_and_graphed(studio):
    driver = studio("highway")
    driver.settle()
    home = driver.scene
    assert isinstance(home, HomeScene)
    driver.play([{"key": "r", "after": 2}, {"hold": "up", "frames": 12, "after": 2}])
    driver.settle()
    record = driver.scene
    recording = record.recording
    assert recording.status is TakeState.RECORDING
    driver.play([{"hold": "up", "frames": 40, "after": 2}, {"hold": "right", "frames": 6}])
    readings = dict(record.env.unwrapped.hud_readings())
    assert readings["Speed"].endswith("mph") and readings["Lane"].endswith(" m")
    driver.play([{"key": "return", "after": 10}])
    assert recording.status is TakeState.SAVED
    driver.settle()
    session = read_session(recording.take.path)
    assert session.steps >= 5 and session.signals["v"][-1] > 0
    assert max(raw["steering"] for raw in session.raw) > 0  # Right steers right
    assert session.signals["lane"][0] in (0.0, 1.0, 2.0)

    driver.play([{"key": "escape"}, {"key": "escape"}])
    driver.settle()
    assert isinstance(driver.scene, HomeScene)
    mine = [row for row in driver.scene.table.rows if row["entry"].path == recording.take.path]
    assert len(mine) == 1 and session.incomplete  # stopped before the 30 s were up

    driver.play([{"click": "home.review"}])
    driver.settle()
    review = driver.scene
    assert isinstance(review, ReviewScene)
    index = next(i for i, row in enumerate(review.table.rows) if row["entry"].path == session.path)
    row = review.table.rows[index]
    assert all(isinstance(row[f"rho:{name}"], float) for name in review.task.spec_names)
    driver.play([{"click": f"review.sessions.row.{index}"}])
    driver.settle()
    assert review.playback is not None and review.playback.steps == session.steps
    assert review.playback.diverges_at is None  # re-simulated exactly from seed and actions
    driver.play([{"click": "review.graph"}])
    driver.settle()
    assert isinstance(driver.scene, GraphScene)
