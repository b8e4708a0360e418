"""Car reward: Gaussian-sampled ramp targets, the MLP regressor, save/load, the reward wrappers."""

import doctest
from dataclasses import replace

import numpy as np
import pytest

import peg_studio.learn.car_reward as car_reward_module
from peg_studio.errors import Cancelled, PegError
from peg_studio.learn.car_reward import (
    CarRewardModel,
    RewardFitConfig,
    fit_car_reward,
    gaussian_reward_samples,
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


def test_docstring_examples_run():
    assert doctest.testmod(car_reward_module).failed == 0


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


def test_fit_is_deterministic_in_its_seed():
    demos, scores = straight_demos()
    points = np.array([[5.0, 5.0], [20.0, 6.0], [10.0, 19.0]])
    first = fit_car_reward(demos, scores, None, seed=3, ranges=RANGES, config=SMALL)
    again = fit_car_reward(demos, scores, None, seed=3, ranges=RANGES, config=SMALL)
    other = fit_car_reward(demos, scores, None, seed=4, ranges=RANGES, config=SMALL)
    np.testing.assert_array_equal(first.predict(points), again.predict(points))
    assert not np.array_equal(first.predict(points), other.predict(points))


def test_numpy_prediction_matches_the_torch_network():
    import torch

    demos, scores = straight_demos()
    model = fit_car_reward(demos, scores, None, seed=0, ranges=RANGES, config=SMALL)
    points = np.random.default_rng(0).uniform([0, 0], [30, 25], size=(50, 2))
    standardized = ((points - model.low) / (model.high - model.low) - model.input_mean) / (
        model.input_std
    )
    with torch.no_grad():
        expected = model.network(torch.as_tensor(standardized, dtype=torch.float32))
    np.testing.assert_allclose(model.predict(points), expected.numpy()[:, 0], atol=1e-5)
    assert model.predict_signals({"x": 3.0, "y": 4.0, "v": 1.0}) == pytest.approx(
        float(model.predict([3.0, 4.0])[0])
    )


def test_save_and_load_round_trip(tmp_path):
    demos, scores = straight_demos()
    model = fit_car_reward(demos, scores, None, seed=0, ranges=RANGES, config=SMALL)
    path = model.save(tmp_path / "reward" / "car_reward.pt")
    loaded = CarRewardModel.load(path)
    points = np.array([[4.0, 5.0], [26.0, 21.0]])
    np.testing.assert_array_equal(loaded.predict(points), model.predict(points))
    assert loaded.features == ("x", "y") and loaded.fit_info == model.fit_info


def test_load_rejects_other_files(tmp_path):
    with pytest.raises(PegError, match="no such reward model"):
        CarRewardModel.load(tmp_path / "missing.pt")
    junk = tmp_path / "junk.pt"
    junk.write_text("not a model")
    with pytest.raises(PegError, match="not a PeG Studio car reward model"):
        CarRewardModel.load(junk)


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


# --- the reward wrappers on the real car task ---------------------------------------------


@pytest.fixture(scope="module")
def car_task():
    from peg_studio.tasks import load_task

    return load_task("car-2d")


@pytest.fixture(scope="module")
def car_model(car_task):
    """A small reward model fitted to three recorded-style drives of the car task."""
    from peg_studio.sim.demonstrators import run_demonstrator
    from peg_studio.worlds import world_of

    env = car_task.make_env()
    drives = [
        run_demonstrator(env, world_of(env).make_demonstrator(name, env, seed), seed=seed)
        for seed, name in enumerate(["good", "good", "bad"])
    ]
    return fit_car_reward(drives, [0.9, 0.9, -0.5], car_task, seed=0, config=SMALL)


def drive(env, name, seed):
    """Run a synthetic driver through a (wrapped) env; returns rewards and the last info."""
    from peg_studio.worlds import world_of

    driver = world_of(env).make_demonstrator(name, env, seed)
    observation, info = env.reset(seed=seed)
    driver.reset(observation, info)
    rewards, first = [], info
    while True:
        action = driver.to_action(driver.act(observation, info))
        observation, reward, terminated, truncated, info = env.step(action)
        rewards.append(reward)
        if terminated or truncated:
            return np.array(rewards), first, info


def test_learned_reward_telescopes_to_the_gain_in_learned_reward(car_task, car_model):
    from peg_studio.learn.car_reward import LearnedRewardWrapper

    env = LearnedRewardWrapper(car_task.make_env(), car_model, task=car_task, scale=10.0)
    rewards, first, last = drive(env, "good", seed=7)
    assert last["goal_reached"] and not last["hard_violation"]
    gain = car_model.predict_signals(last["signals"]) - car_model.predict_signals(first["signals"])
    assert rewards.sum() == pytest.approx(10.0 * gain + 50.0), "progress plus the goal bonus"
    assert gain > 0.2


def test_hard_violation_ends_the_episode_at_the_safety_margin(car_task, car_model):
    from peg_studio.learn.car_reward import LearnedRewardWrapper

    env = LearnedRewardWrapper(
        car_task.make_env(), car_model, task=car_task, penalty=50.0, forfeit=True
    )
    rewards, _, last = drive(env, "bad-close", seed=3)
    assert last["hard_violation"] and not last["goal_reached"]
    assert 1.0 < last["signals"]["d_obs"] < 3.0, "ends at the 3 m margin, before the collision"
    assert rewards.sum() == pytest.approx(-50.0), "a violation forfeits the progress made"
    kept = LearnedRewardWrapper(
        car_task.make_env(), car_model, task=car_task, penalty=50.0, forfeit=False, scale=30.0
    )
    rewards, first, last = drive(kept, "bad-close", seed=3)
    gain = car_model.predict_signals(last["signals"]) - car_model.predict_signals(first["signals"])
    assert rewards.sum() == pytest.approx(30.0 * gain - 50.0)


def test_expert_reward_pays_progress_and_the_goal_bonus(car_task):
    from peg_studio.learn.car_reward import ExpertRewardWrapper

    env = ExpertRewardWrapper(car_task.make_env(), task=car_task, goal_bonus=50.0)
    rewards, first, last = drive(env, "good", seed=2)
    assert last["goal_reached"] and rewards[-1] > 50.0
    progress = first["signals"]["d_goal"] - last["signals"]["d_goal"]
    assert rewards.sum() == pytest.approx(progress + 50.0, abs=1e-6), "4.5 m clearance: no penalty"
    rewards, _, last = drive(env, "bad", seed=2)
    assert last["hard_violation"] and rewards[-1] < -49.0


def test_wrappers_need_the_task_to_know_the_hard_specs(car_task, car_model):
    from peg_studio.learn.car_reward import LearnedRewardWrapper

    with pytest.raises(PegError, match="needs the task"):
        LearnedRewardWrapper(car_task.make_env(), car_model)
