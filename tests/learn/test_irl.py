"""MaxEnt and MCE IRL against values worked out by brute-force enumeration of trajectories."""

import itertools

import numpy as np
import pytest

from peg_studio.errors import ConfigError
from peg_studio.learn.rl.irl import (
    expected_state_visits,
    grid_features,
    maxent_irl,
    mce_irl,
    soft_policy,
)
from peg_studio.learn.rl.model import TabularModel


def small_mdp() -> TabularModel:
    """Start 0, middle 1, goal 2 (terminal), obstacle 3 (terminal); two stochastic actions."""
    t = np.zeros((4, 2, 4))
    t[0, 0] = [0.2, 0.7, 0.1, 0.0]
    t[0, 1] = [0.5, 0.0, 0.3, 0.2]
    t[1, 0] = [0.0, 0.4, 0.6, 0.0]
    t[1, 1] = [0.3, 0.1, 0.0, 0.6]
    t[2, :, 2] = 1.0
    t[3, :, 3] = 1.0
    return TabularModel(t, start_state=0, goal_state=2, obstacle_states=frozenset({3}))


def enumerate_trajectories(model, horizon, start):
    """Every (states, actions, transition probability) from `start`, ending on a terminal or at
    `horizon` states."""
    terminal = model.terminal
    finished = []
    frontier = [((start,), (), 1.0)]
    while frontier:
        states, actions, prob = frontier.pop()
        if terminal[states[-1]] or len(states) == horizon:
            finished.append((states, actions, prob))
            continue
        for a, nxt in itertools.product(range(model.n_actions), range(model.n_states)):
            p = model.transitions[states[-1], a, nxt]
            if p > 0:
                frontier.append(((*states, nxt), (*actions, a), prob * p))
    return finished


REWARDS = np.array([-0.3, 0.5, 1.2, -2.0])
HORIZON = 4


def test_maxent_log_partition_sums_over_all_trajectories():
    model = small_mdp()
    paths = enumerate_trajectories(model, HORIZON, 0)
    partition = sum(p * np.exp(REWARDS[list(s)].sum()) for s, _, p in paths)
    _, log_z = soft_policy(model, REWARDS, HORIZON, "maxent")
    np.testing.assert_allclose(log_z[0, 0], np.log(partition), rtol=1e-12)


def test_maxent_visits_follow_the_local_action_probabilities():
    """Ziebart 2008, Algorithm 1: P(a | s, t) is the share of action a in the partition of the
    continuations from s at step t; the forward pass then runs that policy on the true dynamics."""
    model = small_mdp()

    def local_policy(t, s):
        weights = np.zeros(model.n_actions)
        for states, actions, prob in enumerate_trajectories(model, HORIZON - t, s):
            if actions:
                weights[actions[0]] += prob * np.exp(REWARDS[list(states[1:])].sum())
        return weights / weights.sum()

    expected = np.zeros(4)
    for states, actions, _ in enumerate_trajectories(model, HORIZON, 0):
        prob = 1.0
        for t, a in enumerate(actions):
            prob *= local_policy(t, states[t])[a] * model.transitions[states[t], a, states[t + 1]]
        np.add.at(expected, list(states), prob)

    policies, _ = soft_policy(model, REWARDS, HORIZON, "maxent")
    visits = expected_state_visits(model, policies, np.eye(4)[0])
    np.testing.assert_allclose(visits, expected, rtol=1e-10)


def causal_objective(model, policies, rewards, horizon):
    """E[rewards - sum of log pi(a_t | s_t)] under time-indexed `policies`, by enumeration."""
    total = 0.0
    for states, actions, _ in enumerate_trajectories(model, horizon, 0):
        prob, value = 1.0, rewards[list(states)].sum()
        for t, a in enumerate(actions):
            pi = policies[t, states[t], a]
            prob *= pi * model.transitions[states[t], a, states[t + 1]]
            value -= np.log(pi)
        total += prob * value
    return total


def test_mce_value_is_the_maximum_of_the_causal_entropy_objective():
    model = small_mdp()
    policies, values = soft_policy(model, REWARDS, HORIZON, "mce")
    best = causal_objective(model, policies, REWARDS, HORIZON)
    np.testing.assert_allclose(values[0, 0], best, rtol=1e-12)
    rng = np.random.default_rng(0)
    for _ in range(20):
        logits = np.log(policies) + rng.normal(0.0, 0.5, policies.shape)
        other = np.exp(logits) / np.exp(logits).sum(axis=2, keepdims=True)
        assert causal_objective(model, other, REWARDS, HORIZON) < best


def test_mce_soft_values_by_hand_on_one_step():
    # Horizon 2 from state 0: V = r0 + log sum_a exp(sum_s' T(0, a, s') r(s')).
    model = small_mdp()
    _, values = soft_policy(model, REWARDS, 2, "mce")
    q = [0.2 * -0.3 + 0.7 * 0.5 + 0.1 * 1.2, 0.5 * -0.3 + 0.3 * 1.2 + 0.2 * -2.0]
    np.testing.assert_allclose(values[0, 0], -0.3 + np.log(np.exp(q[0]) + np.exp(q[1])))


def test_the_two_methods_coincide_on_deterministic_dynamics():
    model = deterministic_mdp()
    rewards = np.array([0.1, -0.4, 0.9, -1.0])
    maxent, _ = soft_policy(model, rewards, 5, "maxent")
    mce, _ = soft_policy(model, rewards, 5, "mce")
    np.testing.assert_allclose(maxent, mce, rtol=1e-12)


def deterministic_mdp() -> TabularModel:
    """Action 0 moves 0 -> 1 -> 2 (goal); action 1 stays at 0, or goes from 1 to 3 (obstacle)."""
    t = np.zeros((4, 2, 4))
    t[0, 0, 1] = t[0, 1, 0] = t[1, 0, 2] = t[1, 1, 3] = 1.0
    t[2, :, 2] = t[3, :, 3] = 1.0
    return TabularModel(t, 0, 2, frozenset({3}))


def test_maxent_gradient_is_the_derivative_of_the_demo_log_likelihood():
    # Exact on deterministic dynamics, where the trajectory distribution is a policy's.
    model = deterministic_mdp()
    features = np.eye(4)
    demos = [(0, 1, 2), (0, 0, 1, 2)]

    def log_likelihood(theta):
        rewards = features @ theta
        _, log_z = soft_policy(model, rewards, HORIZON, "maxent")
        return sum(rewards[list(d)].sum() - log_z[0, 0] for d in demos) / len(demos)

    theta = np.array([0.1, -0.2, 0.3, 0.0])
    policies, _ = soft_policy(model, features @ theta, HORIZON, "maxent")
    demo_counts = np.mean([features[list(d)].sum(axis=0) for d in demos], axis=0)
    analytic = demo_counts - expected_state_visits(model, policies, np.eye(4)[0]) @ features
    step = 1e-6
    numeric = [
        (log_likelihood(theta + step * e) - log_likelihood(theta - step * e)) / (2 * step)
        for e in np.eye(4)
    ]
    np.testing.assert_allclose(analytic, numeric, atol=1e-7)


def sample_demos(model, policies, count, rng):
    demos = []
    for _ in range(count):
        states = [model.start_state]
        for t in range(policies.shape[0] - 1):
            if model.terminal[states[-1]]:
                break
            a = rng.choice(model.n_actions, p=policies[t, states[-1]])
            states.append(int(rng.choice(model.n_states, p=model.transitions[states[-1], a])))
        demos.append(states)
    return demos


@pytest.mark.parametrize(("fit", "method"), [(maxent_irl, "maxent"), (mce_irl, "mce")])
def test_fitting_recovers_the_behaviour_that_made_the_demonstrations(fit, method):
    model = small_mdp()
    true_policies, _ = soft_policy(model, REWARDS, HORIZON, method)
    demos = sample_demos(model, true_policies, 3000, np.random.default_rng(1))
    result = fit(model, demos, features=np.eye(4), horizon=HORIZON, iterations=500, l2=0.0)
    fitted, _ = soft_policy(model, result.rewards, HORIZON, method)
    start = np.eye(4)[0]
    true_visits = expected_state_visits(model, true_policies, start)
    assert result.feature_gap < 0.05
    np.testing.assert_allclose(expected_state_visits(model, fitted, start), true_visits, atol=0.05)
    again = fit(model, demos, features=np.eye(4), horizon=HORIZON, iterations=500, l2=0.0)
    np.testing.assert_array_equal(result.rewards, again.rewards)


def test_grid_features_are_one_hot_plus_indicators():
    features = grid_features(small_mdp())
    assert features.shape == (4, 7)
    np.testing.assert_array_equal(features[:, :4], np.eye(4))
    np.testing.assert_array_equal(features[:, 4:], [[1, 0, 0], [1, 0, 0], [0, 0, 1], [0, 1, 0]])


def test_bad_demonstrations_are_clear_errors():
    with pytest.raises(ConfigError, match="at least one demonstration"):
        maxent_irl(small_mdp(), [])
    with pytest.raises(ConfigError, match=r"outside 0\.\.3"):
        mce_irl(small_mdp(), [(0, 9)])
    with pytest.raises(ConfigError, match="choose maxent or mce"):
        soft_policy(small_mdp(), REWARDS, 3, "bayes")
