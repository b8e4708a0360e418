"""A long job shows its progress, and leaving the screen cancels it."""

import time

from peg_studio.progress import report
from peg_studio.ui import catalog
from peg_studio.ui.jobs import JobState


def _slow_reading(task, folders, *, example_folders=(), progress=None):
    """Reads a very large folder: reports progress until it is cancelled."""
    for done in range(2000):
        report(progress, done, 2000, f"reading session {done}")
        time.sleep(0.005)
    raise AssertionError("the job was never cancelled")


def test_leaving_review_or_graph_cancels_their_running_job(studio, monkeypatch):
    monkeypatch.setattr(catalog, "load_catalog", _slow_reading)
    driver = studio("grid-5x5")  # Home is still reading: Review and Graph read for themselves
    for key in ("v", "g"):
        driver.play([{"key": key}], tail_frames=2)
        scene = driver.scene
        job = scene.catalog_job
        deadline = time.monotonic() + 10
        while job.fraction == 0 and time.monotonic() < deadline:  # headless frames are fast
            time.sleep(0.01)
            job.poll()
        assert job.running and job.fraction > 0
        assert job.message.startswith("reading session")
        driver.app.draw(0.0)  # the bar and its message, no failure dialog
        assert driver.scene is scene
        driver.play([{"key": "escape"}], tail_frames=2)
        assert driver.scene.name == "home"
        job.wait(10)
        assert job.state is JobState.CANCELLED
