"""Home's reading and scoring of a big sessions folder can be cancelled (button or Esc)."""

import shutil
import time

import pytest

import peg_studio.session
from peg_studio.paths import EXAMPLES_DIR
from peg_studio.ui.jobs import JobState

COPIES = 300
READ_DELAY_S = 0.01
"""A slow disk: 300 sessions take at least 3 s to read, far longer than the test waits."""


@pytest.fixture
def big_folder(tmp_path, monkeypatch):
    """The task's studio folder holds many copies of a real example session, read slowly."""
    example = next(EXAMPLES_DIR.glob("grid-5x5-synthetic_good-*.pegs"))
    folder = tmp_path / "sessions" / "grid-5x5"
    folder.mkdir(parents=True)
    for index in range(COPIES):
        shutil.copyfile(example, folder / f"grid-5x5-copy-{index:03d}.pegs")
    read_session = peg_studio.session.read_session

    def slow_read(path):
        time.sleep(READ_DELAY_S)
        return read_session(path)

    monkeypatch.setattr(peg_studio.session, "read_session", slow_read)
    return folder


def _wait_for_progress(job):
    deadline = time.monotonic() + 10
    while job.fraction == 0 and time.monotonic() < deadline:  # headless frames are fast
        time.sleep(0.01)
        job.poll()
    assert job.running and job.fraction > 0, "the job ended before it could be cancelled"


@pytest.mark.parametrize("how", [{"click": "home.cancel"}, {"key": "escape"}])
def test_cancel_stops_scoring_a_big_folder_and_home_says_so(studio, big_folder, how):
    driver = studio("grid-5x5")
    home = driver.scene
    job = home.job
    _wait_for_progress(job)
    assert job.message.startswith("reading ")
    assert "home.cancel" in home.widgets()  # shown beside the bar while the job runs
    driver.play([how], tail_frames=2)
    job.wait(10)
    assert job.state is JobState.CANCELLED
    assert job.done < COPIES  # stopped part-way, not read to the end
    driver.play([], tail_frames=2)
    assert driver.scene is home  # Esc cancelled the job instead of quitting
    assert home.job is None and home.catalog is None
    assert home.status.startswith("Scoring cancelled")
    assert "home.cancel" not in home.widgets()
    driver.app.draw(0.0)  # the message, no failure dialog
    assert driver.scene is home
