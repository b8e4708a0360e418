"""MaxEnt and MCE IRL against brute-force enumeration of trajectories and an independent L-BFGS."""

import itertools

import numpy as np
import pytest
from scipy.optimize import minimize

from peg_studio.errors import ConfigError, ConvergenceError
from peg_studio.learn.rl.irl import (
    IRLObjective,
    expected_state_visits,
    grid_features,
    maxent_irl,
    mce_irl,
    soft_policy,
)
from peg_studio.learn.rl.model import TabularModel
from peg_studio.worlds.grid.env import GridWorldEnv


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


def test_maxent_visits_are_those_of_the_trajectory_distribution():
    """P(path) ~ prod T * exp(sum r) (Ziebart 2008, eq. 4): the visits whose feature counts are the
    gradient of log Z; not the local action probabilities run on the true dynamics."""
    model = small_mdp()
    paths = enumerate_trajectories(model, HORIZON, 0)
    weights = np.array([p * np.exp(REWARDS[list(s)].sum()) for s, _, p in paths])
    expected = np.zeros(4)
    for (states, _, _), weight in zip(paths, weights / weights.sum(), strict=True):
        np.add.at(expected, list(states), weight)
    visits = expected_state_visits(model, REWARDS, HORIZON, "maxent", np.eye(4)[0])
    np.testing.assert_allclose(visits, expected, rtol=1e-10)


def test_mce_visits_follow_the_soft_policy_on_the_true_dynamics():
    model = small_mdp()
    policies, _ = soft_policy(model, REWARDS, HORIZON, "mce")
    expected = np.zeros(4)
    for states, actions, prob in enumerate_trajectories(model, HORIZON, 0):
        for t, a in enumerate(actions):
            prob *= policies[t, states[t], a]
        np.add.at(expected, list(states), prob)
    visits = expected_state_visits(model, REWARDS, HORIZON, "mce", np.eye(4)[0])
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


def test_maxent_objective_is_the_demonstrations_mean_log_likelihood():
    """Up to the dynamics' own log-probabilities, which do not depend on theta."""
    model = small_mdp()
    demos = [(0, 1, 2), (0, 0, 3), (0, 1, 1, 2)]
    theta = np.array([0.1, -0.2, 0.3, 0.7])
    objective = IRLObjective("maxent", model, demos, features=np.eye(4), horizon=HORIZON, l2=0.0)
    paths = enumerate_trajectories(model, HORIZON, 0)
    partition = sum(p * np.exp(theta[list(s)].sum()) for s, _, p in paths)

    def likelihood(demo):
        return sum(p * np.exp(theta[list(s)].sum()) for s, _, p in paths if s == demo) / partition

    log_likelihood = np.mean([np.log(likelihood(d)) for d in demos])
    dynamics = np.mean([np.log(sum(p for s, _, p in paths if s == d)) for d in demos])
    value, _ = objective.value_and_gradient(theta)
    np.testing.assert_allclose(value, log_likelihood - dynamics, rtol=1e-12)


@pytest.mark.parametrize("method", ["maxent", "mce"])
def test_the_gradient_is_the_derivative_of_the_objective_on_stochastic_dynamics(method):
    model = small_mdp()
    demos = [(0, 1, 2), (0, 0, 1, 2), (0, 3)]
    objective = IRLObjective(method, model, demos, horizon=HORIZON, l2=0.01)
    theta = np.random.default_rng(3).normal(size=7)
    _, analytic = objective.value_and_gradient(theta)
    step = 1e-6
    numeric = [
        (
            objective.value_and_gradient(theta + step * e)[0]
            - objective.value_and_gradient(theta - step * e)[0]
        )
        / (2 * step)
        for e in np.eye(7)
    ]
    np.testing.assert_allclose(analytic, numeric, atol=1e-7)


def sample_demos(model, rewards, horizon, method, count, rng):
    """Paths drawn from the model each method fits: MCE's soft policy on the true dynamics;
    MaxEnt's action and outcome together in proportion to T(s, a, s') Z(s')."""
    policies, values = soft_policy(model, rewards, horizon, method)
    demos = []
    for _ in range(count):
        states = [model.start_state]
        for t in range(horizon - 1):
            s = states[-1]
            if model.terminal[s]:
                break
            if method == "mce":
                joint = policies[t, s][:, None] * model.transitions[s]
            else:
                joint = model.transitions[s] * np.exp(values[t + 1])[None, :]
            pick = rng.choice(joint.size, p=joint.ravel() / joint.sum())
            states.append(int(pick % model.n_states))
        demos.append(states)
    return demos


@pytest.mark.parametrize(("fit", "method"), [(maxent_irl, "maxent"), (mce_irl, "mce")])
def test_fitting_recovers_the_behaviour_that_made_the_demonstrations(fit, method):
    model = small_mdp()
    demos = sample_demos(model, REWARDS, HORIZON, method, 3000, np.random.default_rng(1))
    result = fit(model, demos, features=np.eye(4), horizon=HORIZON, l2=1e-3)
    start = np.eye(4)[0]
    true_visits = expected_state_visits(model, REWARDS, HORIZON, method, start)
    fitted_visits = expected_state_visits(model, result.rewards, HORIZON, method, start)
    assert result.feature_gap < 0.05
    np.testing.assert_allclose(fitted_visits, true_visits, atol=0.05)
    again = fit(model, demos, features=np.eye(4), horizon=HORIZON, l2=1e-3)
    np.testing.assert_array_equal(result.rewards, again.rewards)


def grid_problem():
    """A 5x5 map with two holes at slip 0.2, and 20 demonstrations sampled from a soft policy."""
    env = GridWorldEnv(desc=("SFFFF", "FHFFF", "FFFHF", "FFFFF", "FFFFG"), slip=0.2)
    model = TabularModel.from_env(env)
    steer = np.where(model.terminal, 0.0, -1.0)
    steer[model.goal_state] = 10.0
    return model, sample_demos(model, steer, 12, "mce", 20, np.random.default_rng(4))


@pytest.mark.parametrize(("fit", "method"), [(maxent_irl, "maxent"), (mce_irl, "mce")])
def test_the_fit_reaches_an_independent_lbfgs_optimum(fit, method):
    """scipy's L-BFGS-B on the same objective, run far tighter: with l2 > 0 the objective is
    l2-strongly concave, so a gradient max-norm <= tol puts theta within sqrt(k) * tol / l2."""
    model, demos = grid_problem()
    l2, tolerance = 0.01, 1e-6
    objective = IRLObjective(method, model, demos, l2=l2)

    def negated(theta):
        value, gradient = objective.value_and_gradient(theta)
        return -value, -gradient

    k = objective.features.shape[1]
    reference = minimize(
        negated,
        np.zeros(k),
        jac=True,
        method="L-BFGS-B",
        options={"gtol": 1e-10, "ftol": 1e-16, "maxiter": 10_000, "maxfun": 20_000},
    )
    reference_norm = np.max(np.abs(reference.jac))
    assert reference_norm <= 1e-7
    result = fit(model, demos, l2=l2, tolerance=tolerance)
    assert 0 < result.iterations < result.evaluations and result.gradient_norm <= tolerance
    bound = np.sqrt(k) * (tolerance + reference_norm) / l2
    assert np.linalg.norm(result.theta - reference.x) <= bound
    np.testing.assert_allclose(result.objective, -reference.fun, rtol=1e-9)
    # Far from where it started (200 Adam steps, the old fit, stopped 0.16 away for MCE).
    assert np.max(np.abs(reference.x)) > 1000 * bound


def test_hitting_the_step_cap_is_an_error():
    model, demos = grid_problem()
    with pytest.raises(ConvergenceError, match=r"after 3 steps.*raise max_iterations"):
        mce_irl(model, demos, max_iterations=3)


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
    with pytest.raises(ConfigError, match="l2 must be at least 0"):
        maxent_irl(small_mdp(), [(0, 2)], l2=-1.0)
