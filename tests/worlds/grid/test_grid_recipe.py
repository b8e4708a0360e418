"""The grid recipe's rewards: scores relative to the worst failure, the goal never worth less."""

import numpy as np
import pytest

from peg_studio.experiments.grid import grid_task, record_grid_demonstrations
from peg_studio.learn.rl.double_q import DoubleQConfig
from peg_studio.worlds.grid.recipe import (
    demo_states,
    grid_rewards,
    relative_scores,
    spread_to_unvisited,
    train_grid_policy,
)


def test_scores_are_shifted_so_that_the_worst_failure_is_zero():
    np.testing.assert_allclose(relative_scores([-0.8, 0.2, 0.5]), [0.0, 1.0, 1.3])
    np.testing.assert_allclose(relative_scores([0.2, 0.5]), [0.2, 0.5])  # no failure: as given


def test_scores_tied_up_to_rounding_are_one_score():
    """Five failures scoring the same but for 1e-9 rank nothing (rescaled, 1e-9 became 400)."""
    tied = [-0.86265037, -0.86265037 + 1.7e-9, -0.86265037 + 4e-10]
    np.testing.assert_array_equal(relative_scores(tied), [0.0, 0.0, 0.0])
    np.testing.assert_allclose(relative_scores([-0.5, -0.5 + 1e-3]), [0.0, 1e-3])


def test_without_a_demonstration_at_the_goal_the_goal_is_worth_a_perfect_score(tmp_path):
    task = grid_task(5)
    env = task.make_env()
    sessions = record_grid_demonstrations(
        task, env, 3, seed=0, out_dir=tmp_path, demonstrator="bad"
    )
    grid = env.unwrapped
    assert all(int(states[-1]) in grid.obstacle_states for states in demo_states(sessions))
    scored = grid_rewards(task, sessions, grid)
    rewards = scored.rewards
    assert rewards[grid.goal_state] == rewards.max()
    # a perfect score, 1, on the scores' shifted scale: above every failure's ramp
    assert rewards[grid.goal_state] == pytest.approx(1.0 - min(0.0, scored.scores.min()))
    assert rewards.min() >= 0.0  # the failures' ramps rise along them, from the worst one's 0
    training = train_grid_policy(task, sessions, env=env, config=DoubleQConfig(episodes=50))
    assert training.demos_at_goal == 0
    assert training.warning is not None and training.warning.startswith(
        "no demonstration reaches the goal"
    )


def test_a_demonstration_at_the_goal_leaves_no_warning(tmp_path):
    task = grid_task(5)
    env = task.make_env(slip=0.0)
    sessions = record_grid_demonstrations(task, env, 2, seed=0, out_dir=tmp_path)
    training = train_grid_policy(task, sessions, env=env, config=DoubleQConfig(episodes=50))
    assert training.demos_at_goal == 2 and training.warning is None
    assert training.rewards[env.unwrapped.goal_state] == training.rewards.max()


def test_the_goal_is_worth_a_perfect_score_above_a_weak_success(tmp_path):
    """A success that scores low (slow, beside obstacles) does not set what the goal is worth."""
    task = grid_task(5)
    env = task.make_env(slip=0.4, map_seed=3)
    sessions = record_grid_demonstrations(task, env, 5, seed=0, out_dir=tmp_path)
    grid = env.unwrapped
    scored = grid_rewards(task, sessions, grid)
    at_goal = [int(states[-1]) == grid.goal_state for states in demo_states(sessions)]
    assert any(at_goal) and scored.scores.max() < 1.0
    perfect = 1.0 - min(0.0, scored.scores.min())
    assert scored.rewards[grid.goal_state] == pytest.approx(perfect)
    demonstrated = np.setdiff1d(np.concatenate(demo_states(sessions)), [grid.goal_state])
    best_cell = scored.rewards[demonstrated].max()  # the best success's cell before the goal
    assert best_cell < max(relative_scores(scored.scores)) < perfect


def test_unvisited_cells_take_the_reward_of_the_nearest_visited_one():
    rewards = np.array([0.0, 0.0, 0.0, 4.0, 0.0, 0.0, 1.0, 0.0, 2.0])
    spread = spread_to_unvisited(rewards, [3, 6, 8], nrow=3, ncol=3)
    # 3x3, visited: (1,0)=4, (2,0)=1, (2,2)=2; (1,1) is one step from 4 and 2: the best, 4
    np.testing.assert_allclose(spread.reshape(3, 3), [[4, 4, 2], [4, 4, 2], [1, 2, 2]])
