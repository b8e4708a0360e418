"""Driving the robot in the studio with the keyboard, as a person does: Up drives it
forward, Right turns it clockwise, Down backs it up; the take is recorded and scored."""

import json
from pathlib import Path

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


def test_review_graph_train_with_tqc_and_replay(studio, tmp_path):
    from peg_studio.experiments.demonstrations import record_synthetic
    from peg_studio.ui.graph import GraphScene
    from peg_studio.ui.review import ReviewScene

    task = load_task("mobile-robot")
    own = tmp_path / "sessions" / "mobile-robot"
    names = ["good", "good", "bad"]
    recorded = record_synthetic(task, task.make_env(), names, seed=3, out_dir=own)
    driver = studio("mobile-robot")
    driver.settle()
    home = driver.scene
    assert home.task.name == "mobile-robot"
    own = [row for row in home.table.rows if not row["entry"].example]
    assert len(own) == 3 and len(home.table.rows) > 3  # and the bundled examples
    driver.play([{"click": "home.review"}])
    driver.settle()
    review = driver.scene
    assert isinstance(review, ReviewScene)
    index = next(i for i, r in enumerate(review.table.rows) if r["entry"].path == recorded[2].path)
    driver.play([{"click": f"review.sessions.row.{index}"}])
    driver.settle()
    # the layout drawn from the recorded seed: the drive re-simulates as recorded
    assert review.playback.steps == recorded[2].steps and review.playback.diverges_at is None
    driver.play([{"click": "review.graph"}])
    driver.settle()
    assert isinstance(driver.scene, GraphScene)
    assert len(driver.scene.result["rows"]) >= 3
    driver.play([{"key": "escape"}, {"key": "escape"}])
    driver.settle()

    driver.play([{"key": "t"}, {"wait": "jobs"}])
    train = driver.scene
    assert train.named["train.agent"].selected_option[0] == "PPO"
    driver.play(
        [{"click": "train.agent"}, {"click": "train.agent.option.TQC", "after": 3}],
    )
    assert train.agent == "tqc" and train.request.options == {"agent": "tqc"}
    # no budget to choose: each agent trains the robot experiment's budget
    assert "train.budget" not in train.named and train.request.budget is None
    train.budgets, train.budget = {"tiny": 300}, "tiny"  # a test's budget, not a preset
    driver.play([{"key": "s"}])
    driver.wait_while(lambda: train.train_job is not None)
    record = json.loads((train.last_run / "run.json").read_text())
    assert record["configuration"]["options"] == {"agent": "tqc"}
    assert Path(record["result"]["policy"]).name == "tqc_learned.pt"
    assert record["result"]["evaluation"]["episodes"] == 10

    driver.play([{"key": "p"}], tail_frames=5)
    replay = driver.scene
    # the first episode, drawn, is the robot's part; that Replay runs all ten and tallies
    # them is the same scene for every world (tests/ui/test_ui_replay.py)
    driver.wait_while(lambda: not replay.episodes, settle=False)
    assert replay.current_run.folder == train.last_run
    assert replay.episodes[0]["frames"]
