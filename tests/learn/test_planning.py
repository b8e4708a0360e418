"""The optimum by value iteration, against probabilities worked out by hand; greedy evaluation."""

import numpy as np
import pytest

from peg_studio.errors import ConfigError
from peg_studio.learn.rl.evaluation import evaluate_policy, success_probability
from peg_studio.learn.rl.model import TabularModel
from peg_studio.learn.rl.planning import plan_safe_reach
from peg_studio.worlds.grid.env import GridWorldEnv


def test_a_patient_action_beats_a_direct_gamble():
    # From 0: action 0 reaches the goal 0.7, the obstacle 0.3. Action 1 stays 0.5, goal 0.4,
    # obstacle 0.1, so repeating it succeeds with 0.4 / (0.4 + 0.1) = 0.8.
    t = np.zeros((3, 2, 3))
    t[0, 0] = [0.0, 0.7, 0.3]
    t[0, 1] = [0.5, 0.4, 0.1]
    t[1, :, 1] = t[2, :, 2] = 1.0
    plan = plan_safe_reach(TabularModel(t, 0, 1, frozenset({2})))
    assert plan.success_probability[0] == pytest.approx(0.8, abs=1e-9)
    assert plan.actions[0] == 1
    assert plan.expected_steps[0] == pytest.approx(2.0)  # geometric with stop chance 0.5
    assert plan.success_probability[1:].tolist() == [1.0, 0.0]


def test_ties_are_broken_towards_the_goal():
    # No obstacle: every policy that moves at all reaches the goal with probability 1 under slip,
    # so only the step count tells the moves apart.
    env = GridWorldEnv(desc=("SFFF", "FFFF", "FFFG"), slip=0.3)
    plan = plan_safe_reach(TabularModel.from_env(env))
    np.testing.assert_allclose(plan.success_probability, 1.0)
    assert plan.actions[env.start_state] in (1, 2)  # down or right
    assert plan.expected_steps[env.start_state] < 10


def test_one_slippery_step_next_to_an_obstacle_by_hand():
    # S G on top, H below S. Moving right: 1 - p + p/4 to G, p/4 into H, p/4 stays,
    # p/4 bumps the top wall and stays. So P = (1 - 3p/4) / (1 - p/2).
    p = 0.4
    env = GridWorldEnv(desc=("SG", "HF"), slip=p)
    plan = plan_safe_reach(TabularModel.from_env(env))
    assert plan.success_probability[env.start_state] == pytest.approx((1 - 3 * p / 4) / (1 - p / 2))
    assert plan.actions[env.start_state] == 2


def test_evaluation_counts_successes_violations_and_steps():
    env = GridWorldEnv(desc=("SFG", "HHH"), slip=0.0, max_steps=10)
    right = evaluate_policy(env, [2] * 6, trials=3, seed=0)
    assert (right.success_rate, right.violation_rate, right.mean_steps) == (1.0, 0.0, 2.0)
    down = evaluate_policy(env, [1] * 6, trials=3, seed=0)
    assert (down.success_rate, down.violation_rate, down.mean_steps) == (0.0, 1.0, 1.0)
    left = evaluate_policy(env, [0] * 6, trials=3, seed=0)
    assert (left.success_rate, left.violation_rate, left.mean_steps) == (0.0, 0.0, 10.0)


def test_evaluation_is_seeded_and_matches_the_planned_probability():
    env = GridWorldEnv(nrow=6, ncol=6, slip=0.2, map_seed=3)
    model = TabularModel.from_env(env)
    plan = plan_safe_reach(model)
    first = evaluate_policy(env, plan.actions, trials=300, seed=5)
    second = evaluate_policy(env, plan.actions, trials=300, seed=5)
    assert first == second
    expected = plan.success_probability[model.start_state]
    assert abs(first.success_rate - expected) < 4 * np.sqrt(expected * (1 - expected) / 300) + 0.01


def test_a_policy_for_another_map_is_rejected():
    with pytest.raises(ConfigError, match="another task"):
        evaluate_policy(GridWorldEnv(desc=("SG",)), [0, 0, 0], trials=1)


def test_exact_success_is_what_the_trials_estimate():
    env = GridWorldEnv(nrow=6, ncol=6, slip=0.3, map_seed=2, max_steps=40)
    model = TabularModel.from_env(env)
    for actions in (plan_safe_reach(model).actions, np.random.default_rng(0).integers(4, size=36)):
        exact = success_probability(model, actions, env.max_steps)
        trials = evaluate_policy(env, actions, trials=2000, seed=1)
        assert abs(trials.success_rate - exact) < 4 * np.sqrt(exact * (1 - exact) / 2000) + 0.005


def test_exact_success_by_hand_and_with_its_step_cap():
    p = 0.4
    model = TabularModel.from_env(GridWorldEnv(desc=("SG", "HF"), slip=p))
    right = [2, 0, 0, 0]
    # One step: 1 - 3p/4 arrives; with no cap the stays repeat: (1 - 3p/4) / (1 - p/2).
    assert success_probability(model, right, 1) == pytest.approx(1 - 3 * p / 4)
    assert success_probability(model, right, 500) == pytest.approx((1 - 3 * p / 4) / (1 - p / 2))
    plan = plan_safe_reach(model)
    assert success_probability(model, plan.actions, 500) == pytest.approx(
        plan.success_probability[model.start_state]
    )
    # Down: 1 - 3p/4 into the obstacle, p/4 slips right into the goal, p/2 stays.
    assert success_probability(model, [1, 0, 0, 0], 500) == pytest.approx((p / 4) / (1 - p / 2))
    with pytest.raises(ConfigError, match="4 states"):
        success_probability(model, [2, 0], 10)
