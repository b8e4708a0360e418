"""What a person sees while and after recording, driven from their side in the headless studio:
the hard specs' bands, the warning as the margin shrinks, the moment a spec breaks, how each
take starts and the summary after it, and the contrast of the text over the world."""

from __future__ import annotations

import numpy as np
import pygame
import pytest

from peg_studio import stl
from peg_studio.input.fake import FakeBackend, FakeJoystick
from peg_studio.session import read_session
from peg_studio.session.take import TakeState
from peg_studio.ui import theme
from peg_studio.ui.home import HomeScene
from peg_studio.ui.record import PLATE, outcome_label
from peg_studio.ui.world_view import Margin

MIN_CONTRAST = 4.5


def _luminance(colour) -> float:
    def channel(value: float) -> float:
        value /= 255
        return value / 12.92 if value <= 0.03928 else ((value + 0.055) / 1.055) ** 2.4

    red, green, blue = (channel(float(v)) for v in colour[:3])
    return 0.2126 * red + 0.7152 * green + 0.0722 * blue


def _contrast(first, second) -> float:
    low, high = sorted((_luminance(first), _luminance(second)))
    return (high + 0.05) / (low + 0.05)


def measured_contrast(surface: pygame.Surface, rect: pygame.Rect) -> tuple[tuple, float]:
    """(background, contrast) of the text in `rect`, from the pixels: the most common colour
    is what is behind the text, the pixel farthest from it the ink."""
    pixels = pygame.surfarray.array3d(surface.subsurface(rect)).reshape(-1, 3)
    colours, counts = np.unique(pixels, axis=0, return_counts=True)
    background = colours[counts.argmax()]
    assert len(colours) > 1, f"no text in {rect}"
    return tuple(int(v) for v in background), max(_contrast(background, c) for c in colours)


def _pixel(driver, x: float, y: float):
    record = driver.scene
    driver.app.draw(0.0)
    return driver.app.window.get_at(tuple(round(v) for v in record.view.camera.to_screen(x, y)))


def _drive_into_the_box(driver):
    """Hold the throttle: the car starts heading for the goal, through the box. Returns what
    each displayed frame showed: (band margin of avoid_obstacles, flashing, HUD alert, the
    pixel 1.5 m above the box, inside its 3 m band)."""
    record = driver.scene
    band_pixel = tuple(round(v) for v in record.view.camera.to_screen(15.0, 17.0))
    seen = []

    def look(app) -> None:
        if record.recording.active:
            alert = record._alert()
            seen.append(
                (
                    record.view.overlay.margins[0],
                    record.flash_left > 0,
                    alert[0] if alert else "",
                    app.window.get_at(band_pixel),
                )
            )

    driver.app.frame_before.append(look)
    try:
        for _ in range(120):
            driver.play([{"hold": "up", "frames": 30}], tail_frames=0)
            if record.recording.ready:
                break
    finally:
        driver.app.frame_before.remove(look)
    driver.settle()
    driver.play([], tail_frames=4)
    return seen


def test_the_car_s_clearance_is_drawn_warns_flashes_and_ends_in_a_red_summary(studio):
    driver = studio("car-2d")
    driver.settle()
    driver.play([{"key": "r", "after": 2}])
    record = driver.scene
    assert [(band.spec, band.description) for band in record.bands] == [
        ("avoid_obstacles", "within 3 m of an obstacle"),
        ("stay_in_workspace", "outside the workspace"),
    ]
    free, band = _pixel(driver, 15.0, 21.0), _pixel(driver, 15.0, 17.0)
    assert free[:3] == theme.world_colour("free") and band.r - band.g > 20  # tinted red

    seen = _drive_into_the_box(driver)
    margins = [margin for margin, *_ in seen]
    assert Margin.WARNING in margins, [(m.value, a) for m, _, a, _ in seen]
    first_warning, first_broken = margins.index(Margin.WARNING), margins.index(Margin.BROKEN)
    assert 0 < first_warning < first_broken  # clear, then close, then broken
    assert set(margins[first_broken:]) == {Margin.BROKEN}  # an always stays broken
    warning_pixel = seen[first_warning][3]
    assert warning_pixel.b < warning_pixel.g - 25 and warning_pixel.b < band.b - 20  # amber
    assert seen[first_warning][2].startswith("CLOSE: avoid_obstacles")
    assert seen[first_broken][1]  # the world flashes at the moment it breaks
    alerts = {alert for _, _, alert, _ in seen[first_broken:]}
    assert len(alerts) == 1 and alerts.pop().startswith("BROKEN: avoid_obstacles at ")

    recording = record.recording
    driver.play([], tail_frames=80)
    assert record.flash_left == 0 and record.summary is recording.last_end  # it stays
    session = read_session(recording.take.path)
    assert session.outcome == "hard_violation"
    step = int(np.argmax(session.signals["d_obs"] < 3.0))  # the offline moment it broke
    summary = record.summary
    assert summary is recording.last_end and summary.violations[0].step == step
    assert outcome_label(summary) == ("HARD VIOLATION", theme.BAD)
    assert record._state_label() == ("HARD VIOLATION", theme.BAD)  # a crash is not green
    moment = f"{step * 0.1:.1f} s (step {step})"
    texts = [text for _, text, _, _ in record.summary_layout(summary)[1]]
    assert texts[0] == f"avoid_obstacles broken at {moment}"
    assert record._alert()[0] == f"BROKEN: avoid_obstacles at {moment}"  # until dismissed
    assert "avoid_obstacles (hard): violated, robustness " in texts[2]
    why = stl.explain(record.task.specs[0].parsed, session.signals, params=session.params, dt=0.1)
    assert texts[3] == f"    {why.when()}: {why.reason()}"  # the closest approach
    assert texts[3].startswith("    at ") and ": d_obs = " in texts[3] and "< 3" in texts[3]

    entry = record.summary_entry
    score_line = f"Score {entry.score:+.3f} (weights: the task's manual DAG)"
    assert score_line in texts and f"Rank {entry.rank} of {record.summary_count} sessions" in (
        " ".join(texts)
    )
    driver.play([{"key": "escape"}, {"key": "escape"}])
    driver.settle()
    home = driver.scene
    assert isinstance(home, HomeScene)
    row = next(row for row in home.table.rows if row["entry"].path == session.path)
    assert (row["score"], row["rank"]) == (entry.score, entry.rank)  # the numbers Home shows


def test_every_take_starts_on_the_throttle_or_f5_and_the_strip_says_so_each_time(studio):
    driver = studio("car-2d")
    driver.play([{"key": "r", "after": 2}])
    record = driver.scene
    recording = record.recording
    hint = "Press the throttle (Up) or F5 to start recording"
    takes = []
    for start in ("throttle", "f5", "throttle"):
        assert recording.ready and record.strip_message() == (hint, theme.TEXT)
        assert record._state_label()[0] == "READY"
        if start == "throttle":
            driver.play([{"hold": "up", "frames": 12}])
        else:
            driver.play([{"key": "f5"}, {"hold": "up", "frames": 12}])
        driver.settle()
        assert recording.status is TakeState.RECORDING
        driver.play([{"hold": "up", "frames": 40}, {"key": "return", "after": 40}])
        driver.settle()
        takes.append(read_session(recording.take.path))
        assert record.summary is recording.last_end and record.strip_message() is None
        assert record._state_label() == ("STOPPED · INCOMPLETE", theme.WARN)
        driver.play([{"key": "return"}])  # Enter closes the summary: the hint is back
        assert record.summary is None and driver.scene is record
    assert [take.seed for take in takes] == [0, 1, 2]
    assert [(take.outcome, take.steps > 5) for take in takes] == [("stopped", True)] * 3
    # a take started by the throttle has it in its first step, the later ones as the first
    assert takes[0].raw[0]["throttle"] > 0 and takes[2].raw[0]["throttle"] > 0


def test_the_throttle_starts_the_next_take_from_the_summary(studio):
    driver = studio("car-2d")
    driver.play([{"key": "r", "after": 2}, {"hold": "up", "frames": 12}])
    driver.settle()
    record = driver.scene
    recording = record.recording
    first = recording.take
    driver.play([{"key": "return"}])
    driver.settle()
    assert record.summary is recording.last_end
    driver.play([{"hold": "up", "frames": 12}])
    driver.settle()
    assert recording.take is not first and recording.status is TakeState.RECORDING
    assert record.summary is None and recording.take.seed == 1


def test_on_the_grid_a_click_closes_the_summary_and_the_next_click_starts_a_take(studio):
    driver = studio("grid-5x5")
    driver.play([{"key": "r", "after": 2}])
    record = driver.scene
    recording = record.recording
    assert [(band.spec, band.description) for band in record.bands] == [
        ("avoid_obstacles", "the obstacle cells (holes)")
    ]
    assert record.strip_message()[0].startswith("Click a highlighted cell")
    driver.play([{"cell": [0, 1]}])
    driver.settle()
    first = recording.take
    driver.play([{"key": "return"}])
    driver.settle()
    assert record.summary is recording.last_end
    driver.play([{"cell": [1, 0]}])  # closes the summary: no move
    assert record.summary is None and recording.take is first
    assert record.strip_message()[0].startswith("Click a highlighted cell")
    driver.play([{"cell": [1, 0]}])
    driver.settle()
    assert recording.take is not first and recording.steps == 1  # the click was its first step


@pytest.mark.parametrize("task", ["grid-5x5", "car-2d"])
def test_the_text_over_the_world_reads_at_4_5_to_1(studio, task):
    driver = studio(task)
    driver.play([{"key": "r", "after": 2}])
    record = driver.scene
    driver.app.draw(0.0)
    _, text_rect, _, _ = record.strip_layout()
    behind, contrast = measured_contrast(driver.app.window, text_rect)  # the start hint
    assert behind == PLATE and contrast >= MIN_CONTRAST

    start = [{"cell": [0, 1]}] if task == "grid-5x5" else [{"hold": "up", "frames": 12}]
    driver.play(start)
    driver.settle()
    driver.play([{"key": "return"}])
    driver.settle()
    driver.play([], tail_frames=4)
    driver.app.draw(0.0)
    _, lines = record.summary_layout(record.summary)
    for area, text, _, _ in lines:
        behind, contrast = measured_contrast(driver.app.window, area)
        assert behind == PLATE and contrast >= MIN_CONTRAST, f"{text!r}: {contrast:.2f}:1"


def test_a_standing_device_warning_sits_in_the_strip_and_reads_at_4_5_to_1(studio):
    driver = studio("car-2d", input_spec="wheel", backend=FakeBackend(FakeJoystick()))
    driver.play([{"key": "r", "after": 2}, {"device": "added", "after": 2}])
    driver.play([{"device": "removed", "after": 2}])
    record = driver.scene
    warning = record.source.warning
    assert "unplugged" in warning and record.strip_message() == (warning, theme.WARN)
    driver.app.draw(0.0)
    _, text_rect, _, _ = record.strip_layout()
    behind, contrast = measured_contrast(driver.app.window, text_rect)
    assert behind == PLATE and contrast >= MIN_CONTRAST
