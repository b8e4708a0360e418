"""The car's reward wrappers on the real car task: learned progress telescopes, a hard
violation ends the episode with the penalty, the expert reward pays progress and the goal."""

import numpy as np
import pytest

from peg_studio.errors import PegError
from peg_studio.learn.car_reward import RewardFitConfig, fit_car_reward
from peg_studio.learn.car_reward_wrappers import ExpertRewardWrapper, LearnedRewardWrapper

# the paper's narrow sigma: these tests look at the reward close around each drive
SMALL = RewardFitConfig(hidden=(32, 32), epochs=8, samples_per_state=10, sigma=0.03)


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
    env = LearnedRewardWrapper(car_task.make_env(), car_model, task=car_task, scale=10.0)
    rewards, first, last = drive(env, "good", seed=7)
    assert last["goal_reached"] and not last["hard_violation"]
    gain = car_model.predict_signals(last["signals"]) - car_model.predict_signals(first["signals"])
    assert rewards.sum() == pytest.approx(10.0 * gain + 50.0), "progress plus the goal bonus"
    assert gain > 0.2


def test_hard_violation_ends_the_episode_at_the_safety_margin(car_task, car_model):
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
    env = ExpertRewardWrapper(car_task.make_env(), task=car_task, goal_bonus=50.0)
    rewards, first, last = drive(env, "good", seed=2)
    assert last["goal_reached"] and rewards[-1] > 50.0
    progress = first["signals"]["d_goal"] - last["signals"]["d_goal"]
    assert rewards.sum() == pytest.approx(progress + 50.0, abs=1e-6), "4.5 m clearance: no penalty"
    around = ExpertRewardWrapper(car_task.make_env(), task=car_task, goal_bonus=50.0, path=True)
    path_rewards, first, last = drive(around, "good", seed=2)
    distance = around.unwrapped.goal_path_distance(4.0)
    gain = [
        distance(np.array([s["x"]]), np.array([s["y"]]))[0]
        for s in (first["signals"], last["signals"])
    ]
    assert path_rewards.sum() == pytest.approx(gain[0] - gain[1] + 50.0, abs=1e-6)
    assert gain[0] - gain[1] > progress, "the path round the obstacle is longer than the line"
    rewards, _, last = drive(env, "bad", seed=2)
    assert last["hard_violation"] and rewards[-1] < -49.0


def test_wrappers_need_the_task_to_know_the_hard_specs(car_task, car_model):
    with pytest.raises(PegError, match="needs the task"):
        LearnedRewardWrapper(car_task.make_env(), car_model)
