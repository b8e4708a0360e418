"""The batched car envs give PPO exactly what the per-env wrapper stack gives it."""

from dataclasses import replace

import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv

from peg_studio.learn.car_reward import RewardFitConfig, fit_car_reward
from peg_studio.learn.rl.car_vec_env import run_episodes
from peg_studio.learn.rl.ppo import CarTrainingConfig, PPOConfig, make_car_env, make_car_vec_env

CONFIG = CarTrainingConfig(ppo=PPOConfig(n_envs=4), max_episode_steps=60)


@pytest.fixture(scope="module")
def car_task():
    from peg_studio.tasks import load_task

    return load_task("car-2d-paper")


@pytest.fixture(scope="module")
def car_model(car_task):
    from peg_studio.sim.demonstrators import run_demonstrator
    from peg_studio.worlds import world_of

    env = car_task.make_env()
    drives = [
        run_demonstrator(env, world_of(env).make_demonstrator(name, env, seed), seed=seed)
        for seed, name in enumerate(["good", "bad"])
    ]
    small = RewardFitConfig(hidden=(16, 16), epochs=4, samples_per_state=5)
    return fit_car_reward(drives, [0.9, 0.3], car_task, seed=0, config=small)


@pytest.mark.parametrize("reward", ["learned", "expert"])
def test_batched_envs_step_as_the_wrapped_envs(car_task, car_model, reward):
    wrapped = make_vec_env(
        lambda: make_car_env(car_task, reward, reward_model=car_model, config=CONFIG),
        n_envs=4,
        seed=3,
        vec_env_cls=DummyVecEnv,
    )
    batched = make_car_vec_env(car_task, reward, reward_model=car_model, config=CONFIG)
    batched.seed(3)
    np.testing.assert_array_equal(wrapped.reset(), batched.reset())
    rng = np.random.default_rng(1)
    ends = {"goal": 0, "violation": 0, "cap": 0}
    for _ in range(250):
        actions = rng.uniform(-1, 1, (4, 2)).astype(np.float32)
        actions[:, 0] = 0.5 + 0.5 * actions[:, 0]
        expected, got = wrapped.step(actions), batched.step(actions)
        for want, have in zip(expected[:3], got[:3], strict=True):
            np.testing.assert_allclose(have, want, rtol=0, atol=1e-5)
        for want, have in zip(expected[3], got[3], strict=True):
            assert have["hard_violation"] == want["hard_violation"]
            assert have["goal_reached"] == want["goal_reached"]
            assert ("terminal_observation" in have) == ("terminal_observation" in want)
            if "terminal_observation" in want:
                np.testing.assert_allclose(
                    have["terminal_observation"], want["terminal_observation"], atol=1e-6
                )
                assert have["TimeLimit.truncated"] == want["TimeLimit.truncated"]
                if want["goal_reached"]:
                    ends["goal"] += 1
                else:
                    ends["violation" if want["hard_violation"] else "cap"] += 1
    assert ends["violation"] and ends["cap"], ends


def test_run_episodes_counts_each_cars_first_episode(car_task):
    env = make_car_vec_env(car_task, "expert", config=replace(CONFIG, penalty=50.0))
    success, violated, returns, steps = run_episodes(
        env, lambda o: np.tile([[1.0, 0.0]], (len(o), 1)), [5, 6, 7, 8]
    )
    assert not success.any() and violated.all(), "full throttle ahead hits the obstacle's margin"
    assert np.all(steps < CONFIG.max_episode_steps) and np.all(returns < -40.0)


def test_a_share_of_the_episodes_starts_from_the_demonstrations(car_task):
    from peg_studio.learn.rl.ppo import demonstration_starts
    from peg_studio.sim.demonstrators import run_demonstrator
    from peg_studio.worlds import world_of

    env = car_task.make_env()
    drive = run_demonstrator(env, world_of(env).make_demonstrator("good", env, 0), seed=0)
    starts = demonstration_starts([drive])
    assert len(starts) == len(drive.observations) - 1, "the drive's last state is left out"
    config = replace(CONFIG, ppo=replace(CONFIG.ppo, n_envs=200), demo_start_share=0.5)
    batched = make_car_vec_env(car_task, "expert", config=config, starts=starts)
    batched.seed(0)
    batched.reset()
    placed = (np.abs(batched.cars.state[:, None, :] - starts[None]).max(axis=2) == 0).any(axis=1)
    assert 60 < placed.sum() < 140, "about half the cars begin at a demonstrated state"
    at_start = ~placed
    start_x, start_y, _ = car_task.make_env().unwrapped.layout.start
    assert np.all(np.abs(batched.cars.state[at_start, 0] - start_x) < 1.0)
    assert np.all(np.abs(batched.cars.state[at_start, 1] - start_y) < 1.0)
    again = make_car_vec_env(car_task, "expert", config=config, starts=starts)
    again.seed(0)
    np.testing.assert_array_equal(again.reset(), batched.scale(batched.cars.observations()))
    no_starts = make_car_vec_env(car_task, "expert", config=config)
    no_starts.seed(0)
    no_starts.reset()
    assert np.all(np.abs(no_starts.cars.state[:, 0] - start_x) < 1.0), "no starts, no share"
    assert (
        make_car_vec_env(car_task, "expert", config=config, starts=demonstration_starts([])).starts
        is None
    ), "no drives, no starts"


def test_a_share_outside_0_to_1_is_refused():
    from peg_studio.errors import ConfigError

    with pytest.raises(ConfigError, match="demo_start_share must be in"):
        CarTrainingConfig(demo_start_share=1.5)
