"""One compute thread is the process owner's choice: the CLI's training commands and the
studio's workers make it; the library functions they call leave the thread count alone."""

import os

import numpy as np
import pytest
import torch

from peg_studio.compute import THREAD_VARIABLES, use_one_compute_thread
from peg_studio.learn.car_reward import RewardFitConfig, fit_car_reward
from peg_studio.learn.rl.ppo import PPOConfig, train_ppo


@pytest.fixture
def thread_calls(monkeypatch):
    """Every `torch.set_num_threads` call made while the test runs (none reach torch)."""
    calls = []
    monkeypatch.setattr(torch, "set_num_threads", calls.append)
    return calls


def test_the_owner_sets_one_thread_for_torch_and_the_native_libraries(monkeypatch, thread_calls):
    for variable in THREAD_VARIABLES:
        monkeypatch.setenv(variable, "2")
    use_one_compute_thread()
    assert [os.environ[variable] for variable in THREAD_VARIABLES] == ["1"] * 3
    assert thread_calls == [1]


def test_fitting_a_car_reward_leaves_the_thread_count_alone(thread_calls):
    before = torch.get_num_threads()
    x = np.linspace(2.0, 28.0, 20)
    demos = [{"x": x, "y": np.full_like(x, 5.0)}, {"x": x, "y": np.full_like(x, 20.0)}]
    config = RewardFitConfig(hidden=(4,), epochs=1, samples_per_state=2)
    fit_car_reward(
        demos, [0.8, -0.6], None, seed=0, ranges={"x": (0, 30), "y": (0, 25)}, config=config
    )
    assert thread_calls == [] and torch.get_num_threads() == before


def test_training_ppo_leaves_the_thread_count_alone(thread_calls):
    import gymnasium as gym

    before = torch.get_num_threads()
    tiny = PPOConfig(n_envs=1, n_steps=32, batch_size=32, n_epochs=1, net_arch=(4,))
    train_ppo(lambda _seed: gym.make("Pendulum-v1"), seed=0, total_timesteps=32, config=tiny)
    assert thread_calls == [] and torch.get_num_threads() == before
