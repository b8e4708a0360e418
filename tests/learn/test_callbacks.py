"""The SB3 training callback: a module-level `BaseCallback` that reports progress on a
fixed stride and stops SB3 training the step its progress callable returns False."""

import gymnasium as gym
import pytest
from stable_baselines3.common.callbacks import BaseCallback

from peg_studio.errors import ConfigError
from peg_studio.learn.rl.callbacks import TrainingProgressCallback


def tiny_ppo():
    from stable_baselines3 import PPO

    return PPO(
        "MlpPolicy",
        gym.make("Pendulum-v1"),
        n_steps=64,
        batch_size=64,
        n_epochs=1,
        seed=0,
        device="cpu",
        policy_kwargs={"net_arch": [8]},
    )


def test_progress_returning_false_stops_sb3_training_at_that_step():
    seen = []

    def stop_past_200(done, total, message):
        seen.append((done, total, message))
        return done < 200

    callback = TrainingProgressCallback(stop_past_200, 5000, every=64)
    assert isinstance(callback, BaseCallback)
    model = tiny_ppo()
    model.learn(total_timesteps=5000, callback=callback)
    # one env: reported at steps 1, 65, 129, ...; the report at 257 says stop, and SB3 stops
    assert [done for done, _, _ in seen] == [1, 65, 129, 193, 257]
    assert {(total, message) for _, total, message in seen} == {(5000, "training PPO")}
    assert callback.cancelled and model.num_timesteps == 257


def test_training_to_the_end_reports_the_total_once_more_and_is_not_cancelled():
    seen = []
    callback = TrainingProgressCallback(lambda *a: seen.append(a), 128, every=100)
    model = tiny_ppo()
    model.learn(total_timesteps=128, callback=callback)
    assert [done for done, _, _ in seen] == [1, 101, 128]
    assert not callback.cancelled and model.num_timesteps == 128


def test_a_stride_below_one_step_is_refused():
    with pytest.raises(ConfigError, match="every >= 1 steps, got 0"):
        TrainingProgressCallback(None, 100, every=0)


def test_the_learning_curve_hears_the_envs_rewards_not_the_normalized_ones():
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    returns = []
    env = VecNormalize(
        make_vec_env("Pendulum-v1", n_envs=1, seed=0), norm_obs=False, norm_reward=True
    )
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    callback = TrainingProgressCallback(
        None, 400, on_episode=lambda episode, value: returns.append(value)
    )
    model.learn(total_timesteps=400, callback=callback)
    # Pendulum's episodes are 200 steps of rewards in [-16.3, 0]; normalized they are far smaller
    assert len(returns) == 2 and all(-3300 < value < -400 for value in returns)
