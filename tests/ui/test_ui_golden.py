"""Small golden screenshots of every scene, compared with a tolerance.

Text is rendered by the SDL_ttf/FreeType inside pygame-ce, whose version is not pinned, so no
comparison is pixel-exact: the whole screenshot may differ a little on average, and each tile
(48 window pixels square) that has content in the golden image (text, lines, a plot) must still
have some: a panel whose content disappears fails even when the average hardly moves.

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
from peg_studio.ui.widgets import Table

GOLDEN_DIR = Path(__file__).parent / "golden"
GOLDEN_SIZE = (320, 213)
WINDOW = (960, 640)
MEAN_TOLERANCE = 3.0
"""Mean absolute difference per channel (0..255) allowed: text such as dates may change."""
TILE = 16
"""Side of a tile of the small screenshot, in its pixels."""
CONTENT_CONTRAST = 4.0
FLAT_CONTRAST = 1.5
"""A tile has content when its luminance varies (standard deviation, 0..255) by at least
CONTENT_CONTRAST; it is blank below FLAT_CONTRAST. A tile with content in the golden image
must not be blank: fonts of another version or a shifted glyph keep a tile's contrast, an
empty table does not."""

FLOWS = {
    "home": [],
    "record": [{"key": "r"}],
    "review": [{"key": "v"}, {"wait": "jobs"}, {"after": 3, "key": "end"}],
    "graph": [{"key": "g"}, {"wait": "jobs"}],
    "train": [{"key": "t"}, {"wait": "jobs"}],
    # paused at the start of the first episode: where the animation stands does not depend
    # on when the worker's episodes arrived
    "replay": [{"key": "y"}, {"wait": "jobs"}, {"key": "space"}, {"key": "home", "after": 2}],
}


def _small(surface):
    scaled = pygame.transform.smoothscale(surface, GOLDEN_SIZE)
    return np.asarray(pygame.surfarray.array3d(scaled), dtype=np.float64)


def _golden(name):
    image = pygame.image.load(str(GOLDEN_DIR / f"{name}.png"))
    return np.asarray(pygame.surfarray.array3d(image), dtype=np.float64)


def _tile_contrast(image):
    """Luminance standard deviation of each TILE x TILE tile, indexed [column, row]."""
    luminance = image @ np.array([0.299, 0.587, 0.114])
    width, height = luminance.shape
    return np.array(
        [
            [luminance[x : x + TILE, y : y + TILE].std() for y in range(0, height, TILE)]
            for x in range(0, width, TILE)
        ]
    )


def _blanked_tiles(actual, expected):
    """Window rects of the tiles that have content in `expected` and none in `actual`."""
    scale = WINDOW[0] // GOLDEN_SIZE[0]
    lost = (_tile_contrast(expected) >= CONTENT_CONTRAST) & (_tile_contrast(actual) < FLAT_CONTRAST)
    side = TILE * scale
    return [pygame.Rect(x * side, y * side, side, side) for x, y in np.argwhere(lost)]


def _differences(actual, expected):
    """What makes `actual` (a small screenshot) differ from `expected` too much; empty if none."""
    problems = []
    difference = np.abs(actual - expected).mean()
    if difference > MEAN_TOLERANCE:
        problems.append(f"differs by {difference:.2f} on average (at most {MEAN_TOLERANCE})")
    problems += [
        f"content is gone from the window region {tuple(rect)}"
        for rect in _blanked_tiles(actual, expected)
    ]
    return problems


@pytest.mark.parametrize("scene", list(FLOWS))
def test_scene_matches_its_golden_screenshot(studio, train_grid_policy, tmp_path, scene):
    if scene == "replay":
        train_grid_policy(tmp_path / "sessions")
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
    problems = _differences(actual, _golden(name))
    assert not problems, f"{name} does not match {golden}: " + "; ".join(problems)


@pytest.mark.parametrize("blanking", ["rows", "whole table"])
def test_a_panel_whose_content_disappears_fails_the_comparison(studio, monkeypatch, blanking):
    # Home with no rows in its session table differs from the golden image by about 2 on
    # average, within MEAN_TOLERANCE: only the tiles' contrast catches it
    driver = studio("grid-5x5", size=WINDOW)
    driver.settle()
    table = driver.scene.table
    assert table.rows  # the golden image shows the bundled example sessions
    if blanking == "rows":
        monkeypatch.setattr(table, "rows", [])
    else:
        monkeypatch.setattr(Table, "draw", lambda self, surface: None)
    driver.app.draw(0.0)
    actual = _small(driver.app.window)
    if blanking == "rows":
        assert np.abs(actual - _golden("home")).mean() <= MEAN_TOLERANCE
    assert _differences(actual, _golden("home"))
    blanked = _blanked_tiles(actual, _golden("home"))
    assert len(blanked) >= 4
    assert all(rect.colliderect(table.rect) for rect in blanked)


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
    assert replay.name == "replay" and replay.current_run.folder == train.last_run
    assert len(replay.episodes) == 10 and replay.position > 0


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
