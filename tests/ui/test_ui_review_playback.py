"""Review's Play/Pause button says what a press will do, however playback stopped."""

import pygame
import pytest


def _drag_timeline(driver):
    """Press the timeline's thumb, drag it to the right and let go, as a person scrubs."""
    slider = driver.scene.named["review.timeline"]
    start = slider.sliding_button.rect.center
    end = (start[0] + slider.rect.width // 3, start[1])
    events = [
        (pygame.MOUSEMOTION, {"pos": start, "rel": (0, 0), "buttons": (0, 0, 0)}),
        (pygame.MOUSEBUTTONDOWN, {"pos": start, "button": 1}),
        (pygame.MOUSEMOTION, {"pos": end, "rel": (end[0] - start[0], 0), "buttons": (1, 0, 0)}),
        (pygame.MOUSEBUTTONUP, {"pos": end, "button": 1}),
    ]
    for kind, fields in events:
        pygame.mouse.set_pos(fields["pos"])
        pygame.event.post(pygame.event.Event(kind, touch=False, **fields))
        driver.play([], tail_frames=2)


@pytest.mark.parametrize("scrub", ["arrow key", "timeline", "plot"])
def test_scrubbing_stops_playback_and_the_button_says_play(studio, scrub):
    driver = studio("grid-5x5")
    driver.settle()
    driver.play([{"key": "v"}, {"wait": "jobs"}], tail_frames=10)
    review = driver.scene
    button = review.named["review.play"]
    assert review.name == "review" and review.playback is not None
    driver.play([{"key": "space"}], tail_frames=2)
    assert review.playing and button.text == "Pause"
    if scrub == "timeline":
        _drag_timeline(driver)
    else:
        driver.play([{"key": "right"} if scrub == "arrow key" else {"click": "review.plot"}])
    assert not review.playing
    assert button.text == "Play"
