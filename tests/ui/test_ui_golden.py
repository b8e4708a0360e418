"""Small golden screenshots of every scene, compared with a tolerance.

Regenerate deliberately with `PEG_STUDIO_REGENERATE_GOLDEN=1` after a visual
change, look at the new PNGs, and commit them.
"""

import os
from pathlib import Path

import numpy as np
import pygame
import pytest

from peg_studio.input.fake import FakeBackend, FakeJoystick
from peg_studio.ui.jobs import JobState

GOLDEN_DIR = Path(__file__).parent / "golden"
GOLDEN_SIZE = (320, 213)
WINDOW = (960, 640)
MEAN_TOLERANCE = 3.0
"""Mean absolute difference per channel (0..255) allowed: text such as dates may change."""

FLOWS = {
    "home": [],
    "record": [{"key": "r"}],
    "review": [{"key": "v"}, {"wait": "jobs"}, {"after": 3, "key": "end"}],
    "graph": [{"key": "g"}, {"wait": "jobs"}],
    "train": [{"key": "t"}, {"wait": "jobs"}],
    "replay": [{"key": "y"}, {"wait": "jobs"}, {"after": 20, "key": "space"}],
}


def _small(surface):
    scaled = pygame.transform.smoothscale(surface, GOLDEN_SIZE)
    return np.asarray(pygame.surfarray.array3d(scaled), dtype=np.float64)


def _train_policy(sessions_dir):
    """A real grid policy for the Replay scene, trained on the bundled examples."""
    from peg_studio.paths import EXAMPLES_DIR
    from peg_studio.session import iter_session_paths
    from peg_studio.ui.training import policy_folder, train_job

    paths = [str(p) for p in iter_session_paths([EXAMPLES_DIR]) if p.name.startswith("grid-5x5-")]
    folder = policy_folder(sessions_dir, "grid-5x5", "learned")
    train_job("grid-5x5", paths, "learned", 0, None, str(folder))


@pytest.mark.parametrize("scene", list(FLOWS))
def test_scene_matches_its_golden_screenshot(studio, tmp_path, scene):
    if scene == "replay":
        _train_policy(tmp_path / "sessions")
    driver = studio("grid-5x5", size=WINDOW)
    driver.settle()
    driver.play(FLOWS[scene], tail_frames=4)
    assert driver.scene.name == scene
    _assert_matches_golden(driver, scene)


def test_wheel_calibration_view_matches_its_golden_screenshot(studio, tmp_path, monkeypatch):
    monkeypatch.setenv("PEG_STUDIO_CONFIG", str(tmp_path / "config"))
    driver = studio("car-2d", size=WINDOW, input_spec="wheel", backend=FakeBackend(FakeJoystick()))
    driver.play(
        [{"key": "r", "after": 2}, {"device": "added", "after": 2}, {"key": "c", "after": 8}],
        tail_frames=4,
    )
    assert driver.scene.name == "calibrate"
    _assert_matches_golden(driver, "calibrate")


def _assert_matches_golden(driver, name):
    driver.app.draw(0.0)
    actual = _small(driver.app.window)
    golden = GOLDEN_DIR / f"{name}.png"
    if os.environ.get("PEG_STUDIO_REGENERATE_GOLDEN"):
        GOLDEN_DIR.mkdir(exist_ok=True)
        pygame.image.save(pygame.transform.smoothscale(driver.app.window, GOLDEN_SIZE), str(golden))
    expected = np.asarray(
        pygame.surfarray.array3d(pygame.image.load(str(golden))), dtype=np.float64
    )
    difference = np.abs(actual - expected).mean()
    assert difference <= MEAN_TOLERANCE, (
        f"{name} differs from {golden} by {difference:.2f} on average"
    )


def test_training_from_the_train_scene_runs_in_a_worker_and_saves_a_policy(studio, tmp_path):
    driver = studio("grid-5x5", size=WINDOW)
    driver.settle()
    driver.play([{"key": "t"}, {"wait": "jobs"}, {"key": "s"}])
    train = driver.scene
    job = train.train_job
    assert job is not None and job.running
    driver.settle()
    assert job.state is JobState.DONE, job.failure
    assert train.result["evaluation"]["trials"] == 100
    assert Path(train.result["policy"]).is_file()
    assert len(job.points) > 10  # the learning curve
    driver.play([{"key": "p"}, {"wait": "jobs"}], tail_frames=30)
    replay = driver.scene
    assert replay.name == "replay" and replay.rollouts is not None
    assert len(replay.rollouts["frames"]) == 10 and replay.position > 0


def test_cancel_stops_training_and_says_so(studio):
    driver = studio("grid-5x5", size=WINDOW)
    driver.settle()
    driver.play([{"key": "t"}, {"wait": "jobs"}, {"key": "s"}, {"key": "escape", "after": 2}])
    train = driver.scene
    assert train.name == "train"  # Esc cancels a running job before it leaves the screen
    driver.settle()
    assert train.status == "Training cancelled." and train.result is None
    driver.play([{"key": "escape"}])
    assert driver.scene.name == "home"
