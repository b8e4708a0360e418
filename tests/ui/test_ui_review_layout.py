"""Review's layout: the replay caption has a strip of its own at every window size."""

import pytest

OPEN_REVIEW = [{"key": "v"}, {"wait": "jobs"}, {"after": 3, "key": "end"}]


@pytest.mark.parametrize(
    "size", [(960, 600), (960, 640), (1280, 800)], ids=lambda s: "x".join(map(str, s))
)
def test_the_step_caption_overlaps_no_other_widget(studio, size):
    driver = studio("car-2d", size=size)
    driver.settle()
    driver.play(OPEN_REVIEW, tail_frames=4)
    review = driver.scene
    assert review.name == "review" and review.playback is not None
    review.playback.diverges_at = 57  # the longest caption: step counter and divergence note
    driver.app.draw(0.0)
    caption = review.caption()
    assert [text.split(" ")[0] for text, _, _ in caption] == ["step", "replay"]
    neighbours = {
        "world view": review.world_rect,
        "plot": review.plot_rect,
        "table": review.table.rect,
        **{name: widget.rect for name, widget in review.named.items()},
    }
    for text, _, rect in caption:
        assert review.caption_rect.contains(rect), f"{text!r} {rect} leaves {review.caption_rect}"
        assert review.replay_rect.contains(rect)
        for name, other in neighbours.items():
            assert not rect.colliderect(other), f"{text!r} {rect} overlaps the {name} {other}"
    (_, _, step), (_, _, note) = caption
    assert not step.colliderect(note)
    assert review.replay_rect.contains(review.world_rect)
    camera = review.playback.camera(review.world_rect)
    assert review.world_rect.contains(camera.viewport)


def test_at_960_px_the_divergence_note_is_shown_whole(studio):
    driver = studio("car-2d", size=(960, 640))
    driver.settle()
    driver.play(OPEN_REVIEW, tail_frames=4)
    review = driver.scene
    review.playback.diverges_at = 1234
    (_, _, _), (note, _, _) = review.caption()
    assert note == "replay differs from the recording from step 1234"


def test_the_timeline_follows_the_keys_not_only_playback(studio):
    driver = studio("grid-5x5", size=(960, 640))
    driver.settle()
    driver.play(OPEN_REVIEW, tail_frames=2)
    review = driver.scene
    slider = review.named["review.timeline"]
    steps = review.playback.steps
    assert review.position == steps and slider.get_current_value() == steps
    driver.play([{"key": "left"}, {"key": "left"}], tail_frames=2)
    assert review.position == steps - 2 and slider.get_current_value() == steps - 2
    driver.play([{"key": "home"}], tail_frames=2)
    assert review.position == 0 and slider.get_current_value() == 0
