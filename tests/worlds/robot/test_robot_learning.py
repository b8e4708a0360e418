"""The robot's rewards, its policy's observation, and a tiny training of each agent."""

import numpy as np
import pytest

from peg_studio.errors import ConfigError
from peg_studio.tasks import load_task
from peg_studio.worlds.car.layouts import BoxObstacle
from peg_studio.worlds.robot.env import RobotLayout
from peg_studio.worlds.robot.learning import (
    RobotTrainingConfig,
    fit_robot_reward,
    make_robot_env,
    rollout_robot_policy,
    train_robot_policy,
)

FORWARD = np.array([1.0, 0.0], dtype=np.float32)


@pytest.fixture(scope="module")
def task():
    return load_task("mobile-robot")


@pytest.fixture(scope="module")
def reward_model(task, tmp_path_factory):
    from peg_studio.experiments.demonstrations import record_synthetic
    from peg_studio.learn.scoring import graph_scores

    names = ["good"] * 4 + ["bad-wander"] * 2
    out = tmp_path_factory.mktemp("demonstrations")
    sessions = record_synthetic(task, task.make_env(), names, seed=0, out_dir=out)
    table = graph_scores(sessions, task, "learned")
    return fit_robot_reward(sessions, table.scores, task, seed=0)


def test_the_learned_reward_rises_all_the_way_to_the_goal(reward_model):
    """The goal's final states enter the fit at the best score: no ridge short of the goal."""
    d_goal = np.linspace(0.15, 3.0, 20)
    for d_obs in (1.0, 2.0, 3.0):
        profile = reward_model.predict(np.column_stack([d_goal, np.full_like(d_goal, d_obs)]))
        assert profile.argmax() == 0, f"peak {d_goal[profile.argmax()]:.2f} m short at {d_obs} m"
    assert reward_model.fit_info["top_states"] == 4 * 40


def start(env, *obstacles, goal=(15.0, 10.0)):
    return env.reset(options={"layout": RobotLayout((5.0, 10.0, 0.0), goal, tuple(obstacles))})


def test_expert_reward_is_progress_times_50_minus_power(task):
    env = make_robot_env(task, "expert")
    start(env)
    _, reward, terminated, _, info = env.step(FORWARD)
    # 0.1 m closer at full speed (30 W)
    assert reward == pytest.approx(50 * 0.1 - 0.01 * 30.0)
    assert not terminated and not info["hard_violation"]
    _, reward, *_ = env.step(np.array([0.0, 1.0], dtype=np.float32))  # turning on the spot
    assert reward == pytest.approx(-0.01 * 3.0)


def test_expert_reward_penalizes_a_hard_violation_and_ends_there(task):
    env = make_robot_env(task, "expert")
    start(env, BoxObstacle(x=6.5, y=10.0, width=0.6, height=0.6))  # face at 6.2
    for _ in range(10):
        _, reward, terminated, _, info = env.step(FORWARD)
        if terminated:
            break
    assert info["hard_violation"] and not info["goal_reached"]
    d_obs = info["signals"]["d_obs"]
    assert d_obs < 0.7
    assert reward == pytest.approx(50 * 0.1 - 0.3 - 200.0 - 10.0 * (1.2 - d_obs))


def test_both_rewards_take_the_same_caution_cost_near_an_obstacle(task, reward_model):
    box = BoxObstacle(x=6.5, y=10.0, width=0.6, height=0.6)  # face at 6.2: d_obs 1.2 at start
    free = RobotTrainingConfig(caution_cost=0.0)
    for reward in ("expert", "learned"):
        steps = []
        for config in (RobotTrainingConfig(), free):
            env = make_robot_env(task, reward, reward_model=reward_model, config=config)
            start(env, box)
            _, paid, *_, info = env.step(FORWARD)
            steps.append(paid)
        assert info["signals"]["d_obs"] == pytest.approx(1.1)
        assert steps[1] - steps[0] == pytest.approx(10.0 * (1.2 - 1.1))
    with pytest.raises(ConfigError, match="caution_m and caution_cost must be >= 0"):
        make_robot_env(task, "expert", config=RobotTrainingConfig(caution_cost=-1.0))


def test_expert_reward_pays_the_terminal_bonus_at_the_goal_whatever_the_power(task):
    env = make_robot_env(task, "expert")
    start(env, goal=(5.55, 10.0))
    rewards = []
    for _ in range(10):
        _, reward, terminated, _, info = env.step(FORWARD)
        rewards.append(reward)
        if terminated:
            break
    assert info["goal_reached"] and info["signals"]["power"] > 25  # low power is soft
    assert rewards[-1] == pytest.approx(50 * 0.1 - 0.3 + 100.0)


def test_the_policy_sees_a_scaled_observation(task):
    env = make_robot_env(task, "expert")
    observation, _ = start(env, goal=(5.0, 15.0))
    assert observation.shape == (21,)
    assert observation[:3] == pytest.approx([0.5, 0.0, 1.0], abs=1e-6)  # 5 m to the left
    assert observation[5:].max() <= 1.0


def test_the_learned_reward_rises_towards_the_goal(task, reward_model):
    near, far = (reward_model.predict_signals({"d_goal": d, "d_obs": 3.0}) for d in (0.5, 8.0))
    assert near > far
    env = make_robot_env(task, "learned", reward_model=reward_model)
    start(env)
    _, reward, *_ = env.step(FORWARD)
    assert reward > 0


@pytest.mark.parametrize("agent", ["ppo", "tqc"])
def test_each_agent_trains_saves_and_replays(task, tmp_path, agent):
    config = RobotTrainingConfig()
    path = train_robot_policy(
        task, agent, "expert", seed=0, total_timesteps=300, out_dir=tmp_path, config=config
    )
    assert path.name == f"{agent}_expert.pt" and path.with_suffix(".json").is_file()
    first = rollout_robot_policy(path, task, episodes=2, seed=5)
    again = rollout_robot_policy(path, task, episodes=2, seed=5)
    assert first.steps.tolist() == again.steps.tolist()
    assert np.array_equal(first.returns, again.returns)


def test_unknown_agent_and_missing_reward_model_are_config_errors(task, tmp_path):
    with pytest.raises(ConfigError, match="unknown agent 'd4pg'"):
        train_robot_policy(task, "d4pg", "expert", seed=0, total_timesteps=10, out_dir=tmp_path)
    with pytest.raises(ConfigError, match="needs a reward model"):
        train_robot_policy(task, "ppo", "learned", seed=0, total_timesteps=10, out_dir=tmp_path)


def test_tqc_keeps_the_best_policy_it_tested(task):
    from sb3_contrib import TQC

    from peg_studio.learn.rl.callbacks import TrainingProgressCallback
    from peg_studio.learn.rl.ppo import run_test_episodes
    from peg_studio.learn.rl.tqc import TQCConfig, select_policy

    config = TQCConfig(learning_starts=100, batch_size=16, select_every=100, select_episodes=1)
    env = make_robot_env(task, "expert")
    model = TQC("MlpPolicy", env, seed=0, device="cpu", **config.sb3_kwargs())
    callback = TrainingProgressCallback(None, 300)
    best = select_policy(model, make_robot_env(task, "expert"), 300, callback, config)
    again = run_test_episodes(env, model, episodes=1, seed=config.select_seed)
    assert model.num_timesteps == 300
    assert best == (again.success_rate, float(again.returns.mean()))
