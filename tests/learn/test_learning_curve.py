"""Live learning curves: Double-Q reports the returns it earns while it trains, in block means."""

import numpy as np
import pytest

from peg_studio.errors import Cancelled, ConfigError
from peg_studio.learn.curve import LearningCurve
from peg_studio.learn.rl.double_q import DoubleQConfig, train_double_q
from peg_studio.learn.rl.model import TabularModel
from peg_studio.tasks import load_task

EPISODES = 300


@pytest.fixture(scope="module")
def grid_model():
    env = load_task("grid-5x5").make_env(seed=0, slip=0.2)
    model = TabularModel.from_env(env)
    env.close()
    return model


def _train(model, seed, **options):
    rewards = np.linspace(0.0, 1.0, model.n_states)
    config = DoubleQConfig(episodes=EPISODES, max_steps=40)
    return train_double_q(model, rewards, rng=np.random.default_rng(seed), config=config, **options)


def test_every_episode_is_reported_with_the_return_it_earned(grid_model):
    reported = []
    policy = _train(
        grid_model, 3, on_episode=lambda episode, value: reported.append((episode, value))
    )
    assert [episode for episode, _ in reported] == list(range(EPISODES))
    np.testing.assert_array_equal([value for _, value in reported], policy.episode_returns)
    assert np.ptp(policy.episode_returns) > 0  # a curve that moves, not a constant
    untouched = _train(grid_model, 3)
    np.testing.assert_array_equal(untouched.q, policy.q)  # listening changes nothing


def test_block_means_of_a_run_are_its_returns_averaged_and_repeat_with_the_seed(grid_model):
    def curve_of(seed):
        points = []
        curve = LearningCurve.with_points(lambda x, y: points.append((x, y)), EPISODES, 40)
        policy = _train(grid_model, seed, on_episode=curve)
        curve.flush()
        return points, policy.episode_returns

    points, returns = curve_of(5)
    block = int(np.ceil(EPISODES / 40))
    assert len(points) == int(np.ceil(EPISODES / block)) <= 40
    starts = range(0, EPISODES, block)
    assert [x for x, _ in points] == [float(min(start + block, EPISODES)) for start in starts]
    expected = [returns[start : start + block].mean() for start in starts]
    np.testing.assert_allclose([y for _, y in points], expected, rtol=1e-12)
    again, _ = curve_of(5)
    assert again == points
    other, _ = curve_of(6)
    assert other != points


def test_flush_emits_the_partial_last_block_once():
    points = []
    curve = LearningCurve(lambda x, y: points.append((x, y)), block=4)
    for episode, value in enumerate([1.0, 2.0, 3.0, 4.0, 10.0, 20.0]):
        curve(episode, value)
    assert points == [(4.0, 2.5)]
    curve.flush()
    curve.flush()
    assert points == [(4.0, 2.5), (6.0, 15.0)]


def test_points_before_a_cancel_reach_the_curve(grid_model):
    points = []
    curve = LearningCurve(lambda x, y: points.append((x, y)), block=10)
    with pytest.raises(Cancelled):
        _train(grid_model, 0, on_episode=curve, progress=lambda done, total, message: done < 100)
    # Cancelled at the report after episode 100: its ten blocks were all emitted.
    assert [x for x, _ in points] == [10.0 * k for k in range(1, 11)]


def test_a_block_needs_an_episode():
    with pytest.raises(ConfigError, match="at least 1 episode"):
        LearningCurve(print, block=0)
