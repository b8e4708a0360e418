"""The Train scene: its heatmap shows the rewards training uses; its curve grows while it trains."""

import numpy as np
import pytest

from peg_studio.learn.rl.double_q import DoubleQConfig
from peg_studio.paths import EXAMPLES_DIR
from peg_studio.session import iter_session_paths
from peg_studio.tasks import load_task
from peg_studio.ui.jobs import JobState
from peg_studio.ui.training import reward_preview
from peg_studio.worlds.grid.recipe import grid_env_for_sessions, train_grid_policy
from peg_studio.worlds.training import TrainRequest, read_training_sessions

MAX_FRAMES = 3000


def test_the_curve_has_points_while_training_runs_and_cancel_keeps_them(studio):
    # The 15x15 grid trains for seconds (11250 episodes): long enough to see the curve grow.
    driver = studio("grid-15x15", size=(960, 640))
    driver.settle()
    driver.play([{"key": "t"}, {"wait": "jobs"}, {"key": "s"}], tail_frames=0)
    train = driver.scene
    job = train.train_job
    assert job is not None and job.running
    for _ in range(MAX_FRAMES):
        driver.app.frame(1 / 60)
        if len(job.points) >= 2 or not job.running:
            break
    assert job.running, f"training ended ({job.state}) before any curve point arrived"
    episodes = [x for x, _ in job.points]
    assert len(episodes) >= 2 and episodes == sorted(episodes) and episodes[0] > 0
    assert job.fraction < 0.9  # still in the Double-Q phase
    # Cancel, then give the scene its redraw interval (0.5 s of frames) to draw the points.
    driver.play([{"key": "escape"}, {"wait": "jobs"}, {"after": 40, "wait": "jobs"}])
    assert job.state is JobState.CANCELLED and train.status == "Training cancelled."
    assert train.curve is not None  # the partial curve was drawn into the scene


@pytest.mark.parametrize("source", ["learned", "manual"])
def test_the_reward_heatmap_is_the_reward_training_uses(source):
    task = load_task("grid-5x5")
    paths = [p for p in iter_session_paths([EXAMPLES_DIR]) if p.name.startswith("grid-5x5-")]
    preview = reward_preview(task, paths, TrainRequest(source=source), False)
    sessions = read_training_sessions(paths).sessions
    env = grid_env_for_sessions(task, sessions)
    training = train_grid_policy(
        task, sessions, env=env, graph=source, config=DoubleQConfig(episodes=1)
    )
    env.close()
    np.testing.assert_array_equal(preview.rewards.ravel(), training.rewards)


def test_failed_demonstrations_only_say_why_the_policy_will_not_go(studio, tmp_path, monkeypatch):
    from peg_studio import paths
    from peg_studio.experiments.grid import record_grid_demonstrations

    monkeypatch.setattr(paths, "EXAMPLES_DIR", tmp_path / "no-examples")  # only the failures
    task = load_task("grid-5x5")
    folder = tmp_path / "sessions" / "grid-5x5"
    record_grid_demonstrations(task, task.make_env(), 2, seed=0, out_dir=folder, demonstrator="bad")
    driver = studio("grid-5x5")
    driver.settle()
    driver.play([{"key": "t"}, {"wait": "jobs"}, {"key": "s"}, {"wait": "jobs"}], tail_frames=4)
    train = driver.scene
    assert train.name == "train" and train.result is not None
    assert train.result["warning"].startswith("no demonstration reaches the goal")
    assert train.status.startswith("Done: success")


def test_sessions_on_two_maps_are_refused_on_the_train_screen(studio, tmp_path, monkeypatch):
    from peg_studio import paths
    from peg_studio.experiments.grid import record_grid_demonstrations

    monkeypatch.setattr(paths, "EXAMPLES_DIR", tmp_path / "no-examples")
    task = load_task("grid-5x5")
    folder = tmp_path / "sessions" / "grid-5x5"
    record_grid_demonstrations(task, task.make_env(), 2, seed=0, out_dir=folder)
    record_grid_demonstrations(task, task.make_env(map_seed=9), 1, seed=5, out_dir=folder)
    driver = studio("grid-5x5")
    driver.settle()
    driver.play([{"key": "t"}, {"wait": "jobs"}, {"after": 10, "wait": "jobs"}], tail_frames=4)
    dialog = driver.scene
    assert dialog.name == "failure", "the Train scene trained on part of the sessions"
    text = " ".join(dialog.body())
    assert "recorded on 2 different maps" in text and "train on the sessions of one map" in text


def test_the_curve_shown_after_training_holds_every_episode(studio):
    # The 8x8 training's last points arrive with its end: they must still be drawn.
    driver = studio("grid-8x8")
    driver.settle()
    driver.play([{"key": "t"}, {"wait": "jobs"}, {"key": "s"}, {"wait": "jobs"}])
    driver.play([{"after": 40, "wait": "jobs"}], tail_frames=4)
    train = driver.scene
    assert train.result is not None and train.status.startswith("Done")
    job = train.curve_source
    assert job is not None and len(job.points) >= 2
    assert train.curve is not None
    assert train.curve_points == len(job.points), "the curve stops before training's end"
