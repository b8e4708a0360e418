"""Review shows why a session scores so: J jumps the replay to each deciding moment."""

from dataclasses import replace

from peg_studio import stl
from peg_studio.ui.review import draw_robustness


def _open_review(studio):
    driver = studio("grid-5x5")
    driver.settle()
    driver.play([{"key": "v"}, {"wait": "jobs"}], tail_frames=10)
    review = driver.scene
    assert review.name == "review" and review.playback is not None
    return driver, review


def test_j_jumps_the_replay_to_each_deciding_moment_violated_specs_first(studio):
    driver, review = _open_review(studio)
    session = review.selected_entry.session
    expected = {
        spec.name: stl.explain(spec.parsed, session.signals, params=session.params, dt=session.dt)
        for spec in review.task.specs
    }
    order = sorted(
        (name for name in expected if expected[name].sample is not None),
        key=lambda name: expected[name].satisfied,
    )
    assert order
    visited = []
    for _ in order:
        driver.play([{"key": "j"}], tail_frames=2)
        visited.append(review.explained)
        assert review.position == expected[review.explained].sample
        assert not review.playing
        caption = " ".join(text for text, _, _ in review.caption())
        assert caption.startswith(f"step {expected[review.explained].sample} ")
        assert review.explained in caption
    assert visited == order
    driver.play([{"key": "j"}], tail_frames=2)
    assert review.explained == order[0]  # round again


def test_the_plot_rings_each_deciding_moment(studio):
    _, review = _open_review(studio)
    assert review.plot is not None
    without = review.plot
    session = review.selected_entry.session
    unmarked = draw_robustness(
        review.task,
        session,
        review.curves,
        {name: replace(e, sample=None) for name, e in review.explanations.items()},
        without.size,
    )
    assert unmarked.axes == without.axes
    assert unmarked.data != without.data


def test_a_click_on_a_deciding_moments_ring_jumps_the_replay_there(studio):
    driver, review = _open_review(studio)
    assert review.plot is not None
    later = [name for name in review.plot.marks if review.explanations[name].sample > 0]
    assert later  # a moment after the start, so that the jump is seen
    for name in later:
        driver.play([{"key": "home"}], tail_frames=2)  # back to the start, away from the mark
        assert review.position == 0
        # the headless script posts MOUSEMOTION and MOUSEBUTTONDOWN at the ring's centre
        driver.play([{"click": f"review.moment.{name}"}], tail_frames=2)
        assert review.explained == name
        assert review.position == review.explanations[name].sample
        assert not review.playing
        caption = " ".join(text for text, _, _ in review.caption())
        assert name in caption
