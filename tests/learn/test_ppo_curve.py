"""PPO's live learning curve: every finished training episode is reported with its return."""

import gymnasium as gym
import numpy as np

from peg_studio.learn.curve import LearningCurve
from peg_studio.learn.rl.ppo import PPOConfig, train_ppo

TINY = PPOConfig(n_envs=2, n_steps=64, batch_size=64, n_epochs=1, net_arch=(8,))
STEPS = 850  # Pendulum episodes last 200 steps: 2 envs x 448 steps -> 4 finished episodes


class EpisodeReturns(gym.Wrapper):
    """Sums the rewards the env hands out, episode by episode, into a shared list."""

    def __init__(self, env, finished):
        super().__init__(env)
        self.finished, self.total = finished, 0.0

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        self.total += float(reward)
        if terminated or truncated:
            self.finished.append(self.total)
            self.total = 0.0
        return observation, reward, terminated, truncated, info


def _train(seed, on_episode):
    earned = []
    train_ppo(
        lambda _seed: EpisodeReturns(gym.make("Pendulum-v1"), earned),
        seed=seed,
        total_timesteps=STEPS,
        config=TINY,
        on_episode=on_episode,
    )
    return earned


def test_each_finished_training_episode_is_reported_with_its_return():
    reported = []
    earned = _train(0, lambda episode, value: reported.append((episode, value)))
    assert len(earned) == 4
    assert [episode for episode, _ in reported] == list(range(len(earned)))
    # The vectorized env hands PPO float32 rewards: equal to float32 precision.
    np.testing.assert_allclose([value for _, value in reported], earned, rtol=1e-5)


def test_same_seed_same_curve_points():
    def points(seed):
        found = []
        curve = LearningCurve(lambda x, y: found.append((x, y)), block=2)
        _train(seed, curve)
        curve.flush()
        return found

    first = points(3)
    assert [x for x, _ in first] == [2.0, 4.0]
    assert points(3) == first
    assert points(4) != first
