"""stable-baselines3 PPO trains on the car env unchanged, without a single warning."""

import warnings

import gymnasium
import numpy as np
import pytest

from peg_studio.worlds import register_envs

register_envs()
CAR_ENV_ID = "peg_studio/Car2D-v0"


@pytest.mark.parametrize("sensors", [False, True])
def test_ppo_runs_a_few_hundred_steps_without_warnings(sensors):
    from stable_baselines3 import PPO

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gymnasium.make(CAR_ENV_ID, sensors=sensors, max_steps=100)
        model = PPO(
            "MlpPolicy",
            env,
            n_steps=64,
            batch_size=32,
            n_epochs=2,
            seed=0,
            device="cpu",
            policy_kwargs={"net_arch": [32, 32]},
        )
        model.learn(total_timesteps=320)
        observation, _ = env.reset(seed=0)
        action, _ = model.predict(observation, deterministic=True)
    assert model.num_timesteps >= 320
    assert env.action_space.contains(action) and np.all(np.abs(action) <= 1)
    env.close()
