"""PPO plumbing: progress callback, cancellation, policy metadata, car training and rollouts."""

import gymnasium as gym
import numpy as np
import pytest

from peg_studio.errors import Cancelled, ConfigError, PegError
from peg_studio.learn.rl.ppo import (
    PPOConfig,
    read_metadata,
    train_ppo,
    write_metadata,
)

TINY = PPOConfig(n_envs=2, n_steps=64, batch_size=64, n_epochs=1, net_arch=(8,))


def pendulum(_seed):
    return gym.make("Pendulum-v1")


def test_progress_callback_reports_and_reaches_the_total():
    calls = []
    model = train_ppo(
        pendulum, seed=0, total_timesteps=256, config=TINY, progress=lambda *a: calls.append(a)
    )
    assert model.num_timesteps >= 256
    done = [c[0] for c in calls]
    assert done == sorted(done) and done[-1] == 256 and all(c[1] == 256 for c in calls)


def test_progress_returning_false_cancels_training():
    seen = []

    def stop_early(done, total, message):
        seen.append(done)
        return done < 100

    with pytest.raises(Cancelled, match="cancelled at"):
        train_ppo(pendulum, seed=0, total_timesteps=5000, config=TINY, progress=stop_early)
    assert seen[-1] < 5000


def test_training_is_deterministic_in_its_seed():
    observation = np.array([1.0, 0.0, 0.0], dtype=np.float32)
    actions = [
        train_ppo(pendulum, seed=seed, total_timesteps=128, config=TINY).predict(
            observation, deterministic=True
        )[0]
        for seed in (5, 5, 6)
    ]
    np.testing.assert_array_equal(actions[0], actions[1])
    assert not np.array_equal(actions[0], actions[2])


def test_config_rejects_nonsense():
    with pytest.raises(ConfigError, match="n_steps must be >= 1"):
        PPOConfig(n_steps=0)
    with pytest.raises(ConfigError, match="total_timesteps"):
        train_ppo(pendulum, seed=0, total_timesteps=0, config=TINY)


def test_metadata_round_trip_and_errors(tmp_path):
    model_path = tmp_path / "policy.zip"
    json_path = write_metadata(model_path, {"task": "car-2d", "seed": 1})
    assert json_path == tmp_path / "policy.json"
    assert read_metadata(model_path)["task"] == "car-2d"
    with pytest.raises(PegError, match="missing"):
        read_metadata(tmp_path / "other.zip")
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(PegError, match="not a PeG Studio policy"):
        read_metadata(tmp_path / "bad.zip")
