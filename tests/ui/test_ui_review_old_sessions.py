"""Review of a car take recorded before the steering sign was fixed (format version 2): it
re-simulates along the path it recorded, with no "replay differs" note."""

import shutil
from pathlib import Path

from peg_studio.ui.review import ReviewScene

FIXTURE = Path(__file__).parents[1] / "fixtures" / "session-v2-car.pegs"


def test_an_old_car_take_replays_in_review_as_it_was_driven(studio, tmp_path):
    folder = tmp_path / "sessions" / "car-2d"
    folder.mkdir(parents=True)
    taken = Path(shutil.copy(FIXTURE, folder / "old-take.pegs"))
    driver = studio("car-2d")
    driver.settle()
    driver.play([{"click": "home.review"}])
    driver.settle()
    review = driver.scene
    assert isinstance(review, ReviewScene)
    index = next(i for i, row in enumerate(review.table.rows) if row["entry"].path == taken)
    driver.play([{"click": f"review.sessions.row.{index}"}])
    driver.settle()
    assert review.selected_entry.path == taken and review.playback is not None
    assert review.playback.steps == review.selected_entry.session.steps
    assert review.playback.diverges_at is None
