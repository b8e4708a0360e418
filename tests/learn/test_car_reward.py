"""Car reward fitting: Gaussian-sampled ramp targets and the MLP regressor."""

from dataclasses import replace

import numpy as np
import pytest

from peg_studio.errors import Cancelled, PegError
from peg_studio.learn.car_reward import (
    RewardFitConfig,
    fit_car_reward,
    gaussian_reward_samples,
    goal_states,
    scale_scores,
)

RANGES = {"x": (0.0, 30.0), "y": (0.0, 25.0)}
# the paper's narrow sigma: these tests look at the reward close around each drive
SMALL = RewardFitConfig(hidden=(32, 32), epochs=8, samples_per_state=10, sigma=0.03)


def straight_demos():
    """Two good drives along y = 5 from x = 2 to 28, one bad drive along y = 20."""
    x = np.linspace(2.0, 28.0, 60)
    good = {"x": x, "y": np.full_like(x, 5.0)}
    good2 = {"x": x, "y": np.full_like(x, 5.5)}
    bad = {"x": x, "y": np.full_like(x, 20.0)}
    return [good, good2, bad], [0.8, 0.8, -0.6]


def test_gaussian_targets_follow_the_kernel():
    states = np.array([[0.2, 0.3], [0.7, 0.1]])
    rewards = np.array([0.5, -2.0])
    inputs, targets = gaussian_reward_samples(
        states, rewards, sigma=0.03, samples_per_state=20, rng=np.random.default_rng(1)
    )
    assert inputs.shape == (40, 2) and targets.shape == (40,)
    means = np.repeat(states, 20, axis=0)
    expected = np.repeat(rewards, 20) * np.exp(
        -np.sum((inputs - means) ** 2, axis=1) / (2 * 0.03**2)
    )
    np.testing.assert_allclose(targets, expected)
    assert 0.01 < np.std(inputs[:20, 0]) < 0.06


def test_minmax_scaling_keeps_the_ranking_and_makes_the_worst_repel():
    scores = np.array([0.89, 0.88, 0.34, 0.33])
    scaled = scale_scores(scores, "minmax")
    np.testing.assert_allclose(scaled[[0, 3]], [1.0, -1.0])
    assert np.all(np.diff(scaled) < 0)
    np.testing.assert_array_equal(scale_scores(scores, "none"), scores)
    np.testing.assert_array_equal(scale_scores(np.array([0.5, 0.5]), "minmax"), [0.5, 0.5])


def test_positive_but_worse_drives_get_negative_reward_after_scaling():
    demos, _ = straight_demos()
    points = [[27, 20]]
    for scaling, sign in (("minmax", -1), ("none", 1)):
        config = RewardFitConfig(
            hidden=(32, 32), epochs=8, samples_per_state=10, score_scaling=scaling
        )
        model = fit_car_reward(demos, [0.9, 0.9, 0.3], None, seed=0, ranges=RANGES, config=config)
        assert np.sign(model.predict(points)[0]) == sign


def test_learned_reward_ramps_along_good_and_is_negative_on_bad():
    demos, scores = straight_demos()
    pinned = replace(SMALL, background_samples=None)
    model = fit_car_reward(demos, scores, None, seed=0, ranges=RANGES, config=pinned)
    start, end, bad_end, far = model.predict([[3, 5.2], [27, 5.2], [27, 20], [15, 12.5]])
    assert end > start + 0.3
    assert bad_end < -0.1
    assert abs(far) < 0.1, "the background samples pin the reward to 0 off the demonstrations"
    assert model.fit_info["background_samples"] > 0
    free = fit_car_reward(demos, scores, None, seed=0, ranges=RANGES, config=SMALL)
    assert free.fit_info["background_samples"] == 0
    assert model.fit_info["demos"] == 3 and model.fit_info["states"] == 180


def test_top_states_are_rated_as_the_best_drive_and_nothing_else_changes():
    demos, scores = straight_demos()
    top = {"x": np.full(30, 15.0), "y": np.full(30, 12.5)}  # away from every drive
    plain = fit_car_reward(demos, scores, None, seed=0, ranges=RANGES, config=SMALL)
    topped = fit_car_reward(
        demos, scores, None, seed=0, ranges=RANGES, config=SMALL, top_states=top
    )
    # the best ramp reward is 0.8, spread by the same decaying Gaussian samples
    assert topped.predict([[15.0, 12.5]])[0] > plain.predict([[15.0, 12.5]])[0] + 0.2
    assert topped.fit_info["top_states"] == 30 and "top_states" not in plain.fit_info
    with pytest.raises(PegError, match="top_states has no signal 'y'"):
        fit_car_reward(demos, scores, None, seed=0, ranges=RANGES, top_states={"x": top["x"]})


def test_goal_states_are_the_goal_reaching_drives_last_states():
    from types import SimpleNamespace

    demos, _ = straight_demos()
    sessions = [
        SimpleNamespace(signals=demo, outcome=outcome)
        for demo, outcome in zip(
            demos, ["goal_reached", "goal_reached", "hard_violation"], strict=True
        )
    ]
    top = goal_states(sessions, copies=3)
    assert top is not None
    np.testing.assert_array_equal(top["x"], [28.0] * 6)
    np.testing.assert_array_equal(top["y"], [5.0] * 3 + [5.5] * 3)
    assert goal_states(sessions[2:]) is None, "no drive reached the goal"


def test_fit_is_deterministic_in_its_seed():
    demos, scores = straight_demos()
    points = np.array([[5.0, 5.0], [20.0, 6.0], [10.0, 19.0]])
    first = fit_car_reward(demos, scores, None, seed=3, ranges=RANGES, config=SMALL)
    again = fit_car_reward(demos, scores, None, seed=3, ranges=RANGES, config=SMALL)
    other = fit_car_reward(demos, scores, None, seed=4, ranges=RANGES, config=SMALL)
    np.testing.assert_array_equal(first.predict(points), again.predict(points))
    assert not np.array_equal(first.predict(points), other.predict(points))


def test_progress_reports_each_epoch_and_cancels():
    demos, scores = straight_demos()
    calls = []
    fit_car_reward(
        demos,
        scores,
        None,
        seed=0,
        ranges=RANGES,
        config=SMALL,
        progress=lambda *a: calls.append(a),
    )
    assert [c[0] for c in calls] == list(range(1, SMALL.epochs + 1))
    with pytest.raises(Cancelled):
        fit_car_reward(
            demos, scores, None, seed=0, ranges=RANGES, config=SMALL, progress=lambda d, t, m: d < 2
        )


def test_bad_input_is_a_clear_error():
    demos, scores = straight_demos()
    with pytest.raises(PegError, match="2 scores for 3 demonstrations"):
        fit_car_reward(demos, scores[:2], None, seed=0, ranges=RANGES)
    with pytest.raises(PegError, match="no signal 'v'"):
        fit_car_reward(
            demos, scores, None, seed=0, ranges=RANGES, config=RewardFitConfig(features=("x", "v"))
        )
    with pytest.raises(PegError, match="no demonstrations"):
        fit_car_reward([], [], None, seed=0, ranges=RANGES)
    with pytest.raises(PegError, match="sigma must be > 0"):
        RewardFitConfig(sigma=0.0)
    with pytest.raises(PegError, match="unknown score_scaling 'rank'"):
        RewardFitConfig(score_scaling="rank")
