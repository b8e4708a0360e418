"""The car env as PPO trains on it: module-level wrappers, checkable with `isinstance`,
around the task's env: `CarObservation` outermost, then `ForwardGear`, then the reward."""

import numpy as np
import pytest

from peg_studio.learn.car_reward_model import CarRewardModel, build_network
from peg_studio.learn.car_reward_wrappers import ExpertRewardWrapper, LearnedRewardWrapper
from peg_studio.learn.rl.car_wrappers import CarObservation, ForwardGear
from peg_studio.learn.rl.ppo import CarTrainingConfig, make_car_env

REWARD_WRAPPERS = {"learned": LearnedRewardWrapper, "expert": ExpertRewardWrapper}


@pytest.fixture(scope="module")
def car_task():
    from peg_studio.tasks import load_task

    return load_task("car-2d")


@pytest.fixture(scope="module")
def reward_model():
    """An unfitted model over x and y: the wrappers only need something to predict."""
    import torch

    torch.manual_seed(0)
    return CarRewardModel(
        features=("x", "y"),
        low=np.zeros(2),
        high=np.array([30.0, 25.0]),
        input_mean=np.full(2, 0.5),
        input_std=np.full(2, 0.3),
        hidden=(8,),
        network=build_network(2, (8,)),
    )


@pytest.mark.parametrize("reward", ["learned", "expert"])
def test_the_training_env_is_observation_over_gear_over_reward(car_task, reward_model, reward):
    env = make_car_env(car_task, reward, reward_model=reward_model)
    assert isinstance(env, CarObservation)
    assert isinstance(env.env, ForwardGear)
    assert isinstance(env.env.env, REWARD_WRAPPERS[reward])
    assert not isinstance(env.env.env.env, (CarObservation, ForwardGear, *REWARD_WRAPPERS.values()))
    env.close()


def test_reversing_allowed_leaves_the_gear_to_the_policy(car_task):
    env = make_car_env(car_task, "expert", config=CarTrainingConfig(forward_only=False))
    assert isinstance(env, CarObservation) and isinstance(env.env, ExpertRewardWrapper)
    assert env.action_space.shape == env.unwrapped.action_space.shape == (3,)
    env.close()


def test_forward_gear_takes_two_axes_and_drives_forward(car_task):
    env = make_car_env(car_task, "expert")
    assert env.action_space.shape == (2,)
    gear = env.env
    np.testing.assert_array_equal(gear.action(np.array([0.5, -2.0])), [0.5, -1.0, 1.0])
    env.close()


def test_observation_is_scaled_by_the_workspace_and_the_limits(car_task):
    env = make_car_env(car_task, "expert")
    observation, info = env.reset(seed=0)
    base = env.unwrapped
    assert env.observation_space.contains(observation)
    assert observation[0] == pytest.approx(2 * info["signals"]["x"] / base.width - 1, abs=1e-6)
    assert observation[1] == pytest.approx(2 * info["signals"]["y"] / base.height - 1, abs=1e-6)
    assert observation[2] ** 2 + observation[3] ** 2 == pytest.approx(1.0, abs=1e-6)
    for _ in range(20):
        observation, *_ = env.step(np.array([1.0, 0.3], dtype=np.float32))
        assert env.observation_space.contains(observation)
    assert observation[4] > 0, "full throttle in forward gear: the speed is positive"
    env.close()
