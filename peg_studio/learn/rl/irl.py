"""The IRL baselines on the grid: MaxEnt IRL (Ziebart 2008) and MCE IRL (Ziebart 2010).

Both fit a linear state reward `r(s) = features[s] @ theta` so that the
expected feature counts of a soft-optimal policy match the demonstrations';
they differ only in the backward pass. MaxEnt weighs whole trajectories,
`Z(s) = e^{r(s)} sum_a sum_s' T(s, a, s') Z(s')` (a log of an expectation);
MCE conditions causally on the dynamics, `V(s) = log sum_a exp(r(s) +
sum_s' T(s, a, s') V(s'))` (an expectation of a log). On a deterministic MDP
the two coincide. Trajectories are finite: they end on entering a terminal
state (goal, obstacle) or after `horizon` states; every visited state's
reward counts, the first one included.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from peg_studio.errors import ConfigError
from peg_studio.learn.rl.model import TabularModel
from peg_studio.progress import ProgressCallback, report

__all__ = [
    "IRLResult",
    "expected_state_visits",
    "grid_features",
    "maxent_irl",
    "mce_irl",
    "soft_policy",
]

Method = Literal["maxent", "mce"]


def grid_features(model: TabularModel) -> np.ndarray:
    """One-hot state features plus free / obstacle / goal indicators: (n_states, n_states + 3)."""
    n = model.n_states
    obstacle = np.zeros(n)
    obstacle[list(model.obstacle_states)] = 1.0
    goal = np.zeros(n)
    goal[model.goal_state] = 1.0
    free = 1.0 - obstacle - goal
    return np.hstack([np.eye(n), free[:, None], obstacle[:, None], goal[:, None]])


def _logsumexp(x: NDArray[np.float64], axis: int) -> NDArray[np.float64]:
    peak = np.max(x, axis=axis, keepdims=True)
    total: NDArray[np.float64] = np.squeeze(peak, axis=axis) + np.log(
        np.sum(np.exp(x - peak), axis=axis)
    )
    return total


def _sparse_transitions(model: TabularModel) -> tuple[np.ndarray, np.ndarray]:
    """Successor states and log-probabilities per (state, action), padded to the widest row.

    A grid move has at most five outcomes, so this is much smaller than the dense
    tensor, and the log-space sums stay exact where probabilities are zero.
    """
    outcomes = model.outcomes()
    width = max(len(nxt) for row in outcomes for nxt, _ in row)
    successors = np.zeros((model.n_states, model.n_actions, width), dtype=np.int64)
    log_probs = np.full((model.n_states, model.n_actions, width), -np.inf)
    for s, row in enumerate(outcomes):
        for a, (nxt, _) in enumerate(row):
            successors[s, a, : len(nxt)] = nxt
            log_probs[s, a, : len(nxt)] = np.log(model.transitions[s, a, list(nxt)])
    return successors, log_probs


def soft_policy(
    model: TabularModel,
    rewards: np.ndarray,
    horizon: int,
    method: Method,
    *,
    sparse: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The backward pass: time-indexed soft-optimal policies and soft values.

    Returns
    -------
    policies : ndarray, shape (horizon, n_states, n_actions)
        `policies[t, s, a]` = P(a | s at step t); rows of terminal states are
        uniform and never used.
    values : ndarray, shape (horizon, n_states)
        MaxEnt: `log Z_t(s)`, the log-partition of the trajectories' rest from s
        at step t; MCE: the soft value `V_t(s)`. Both include `r(s)`.

    `sparse` is `_sparse_transitions(model)` when the caller reuses it across calls.
    """
    if method not in ("maxent", "mce"):
        raise ConfigError(f"unknown IRL method {method!r}; choose maxent or mce")
    if horizon < 1:
        raise ConfigError(f"horizon must be at least 1 state, got {horizon}")
    successors, log_probs = sparse if sparse is not None else _sparse_transitions(model)
    probs = np.exp(log_probs)
    terminal = model.terminal
    values = np.empty((horizon, model.n_states))
    policies = np.full((horizon, model.n_states, model.n_actions), 1.0 / model.n_actions)
    values[-1] = rewards
    for step in range(horizon - 2, -1, -1):
        later = values[step + 1][successors]  # (n_states, n_actions, k)
        if method == "maxent":
            action_terms = _logsumexp(log_probs + later, axis=2)  # log sum_s' T Z
        else:
            action_terms = np.sum(probs * later, axis=2)  # sum_s' T V
        soft = _logsumexp(action_terms, axis=1)
        policies[step] = np.where(
            terminal[:, None], policies[step], np.exp(action_terms - soft[:, None])
        )
        values[step] = np.where(terminal, rewards, rewards + soft)
    return policies, values


def expected_state_visits(
    model: TabularModel, policies: np.ndarray, start_distribution: np.ndarray
) -> np.ndarray:
    """The forward pass: expected visits of every state over a trajectory, shape (n_states,)."""
    flat = model.transitions.reshape(-1, model.n_states)  # (state, action) -> next state
    alive = ~model.terminal
    occupancy = np.asarray(start_distribution, dtype=np.float64).copy()
    visits = occupancy.copy()
    for step in range(policies.shape[0] - 1):
        moving = (occupancy * alive)[:, None] * policies[step]
        occupancy = moving.reshape(-1) @ flat
        visits += occupancy
    return visits


@dataclass(frozen=True, eq=False)
class IRLResult:
    """A fitted reward and how the fit ended.

    `feature_gap` is the max-norm of (demo - expected) feature counts at the
    returned `theta`: near 0 means the soft-optimal policy reproduces the
    demonstrations' statistics.
    """

    method: str
    rewards: np.ndarray
    theta: np.ndarray
    iterations: int
    feature_gap: float
    horizon: int


def _fit(
    method: Method,
    model: TabularModel,
    demo_states: Sequence[Sequence[int]],
    *,
    features: np.ndarray | None,
    horizon: int | None,
    iterations: int,
    learning_rate: float,
    l2: float,
    tolerance: float,
    progress: ProgressCallback | None,
) -> IRLResult:
    if not demo_states:
        raise ConfigError("IRL needs at least one demonstration")
    features = grid_features(model) if features is None else np.asarray(features, float)
    if features.shape[0] != model.n_states:
        raise ConfigError(
            f"features have {features.shape[0]} rows but the model has {model.n_states} states"
        )
    demos = [np.asarray(states, dtype=np.int64) for states in demo_states]
    for index, states in enumerate(demos):
        if states.size == 0 or states.min() < 0 or states.max() >= model.n_states:
            raise ConfigError(
                f"demonstration {index} is empty or visits a state outside 0..{model.n_states - 1}"
            )
    horizon = horizon or max(len(states) for states in demos)
    demo_counts = np.mean([features[states[:horizon]].sum(axis=0) for states in demos], axis=0)
    start = np.bincount([states[0] for states in demos], minlength=model.n_states) / len(demos)

    sparse = _sparse_transitions(model)
    theta = np.zeros(features.shape[1])
    # Adam (Kingma & Ba 2015): the feature-count gradient's scale grows with the horizon.
    first, second = np.zeros_like(theta), np.zeros_like(theta)
    beta1, beta2 = 0.9, 0.999
    gap = np.inf
    done = 0
    for done in range(1, iterations + 1):
        rewards = features @ theta
        policies, _ = soft_policy(model, rewards, horizon, method, sparse=sparse)
        expected = expected_state_visits(model, policies, start) @ features
        gradient = demo_counts - expected - l2 * theta
        gap = float(np.max(np.abs(demo_counts - expected)))
        if gap < tolerance:
            break
        first = beta1 * first + (1 - beta1) * gradient
        second = beta2 * second + (1 - beta2) * gradient**2
        step = (
            learning_rate
            * (first / (1 - beta1**done))
            / (np.sqrt(second / (1 - beta2**done)) + 1e-8)
        )
        theta = theta + step
        report(progress, done, iterations, f"{method} IRL")
    return IRLResult(
        method=method,
        rewards=features @ theta,
        theta=theta,
        iterations=done,
        feature_gap=gap,
        horizon=horizon,
    )


def maxent_irl(
    model: TabularModel,
    demo_states: Sequence[Sequence[int]],
    *,
    features: np.ndarray | None = None,
    horizon: int | None = None,
    iterations: int = 200,
    learning_rate: float = 0.1,
    l2: float = 0.01,
    tolerance: float = 1e-3,
    progress: ProgressCallback | None = None,
) -> IRLResult:
    """Maximum-entropy IRL: the reward under which the demonstrations are most likely.

    Parameters
    ----------
    model : TabularModel
        The true dynamics (both baselines are model-based).
    demo_states : sequence of sequences of int
        Visited states of each demonstration, start first.
    features : ndarray, shape (n_states, k), optional
        Default `grid_features(model)`.
    horizon : int, optional
        Trajectory length in states; default the longest demonstration.
    iterations, learning_rate, l2, tolerance
        Adam steps on the log-likelihood with an L2 penalty on theta;
        stops early when the feature gap is below `tolerance`.

    Notes
    -----
    Each iteration costs O(horizon * n_states^2 * n_actions).

    References
    ----------
    B. D. Ziebart et al., "Maximum entropy inverse reinforcement learning", AAAI 2008.
    """
    return _fit(
        "maxent",
        model,
        demo_states,
        features=features,
        horizon=horizon,
        iterations=iterations,
        learning_rate=learning_rate,
        l2=l2,
        tolerance=tolerance,
        progress=progress,
    )


def mce_irl(
    model: TabularModel,
    demo_states: Sequence[Sequence[int]],
    *,
    features: np.ndarray | None = None,
    horizon: int | None = None,
    iterations: int = 200,
    learning_rate: float = 0.1,
    l2: float = 0.01,
    tolerance: float = 1e-3,
    progress: ProgressCallback | None = None,
) -> IRLResult:
    """Maximum-causal-entropy IRL; the parameters are those of `maxent_irl`.

    References
    ----------
    B. D. Ziebart, J. A. Bagnell and A. K. Dey, "Modeling interaction via the
    principle of maximum causal entropy", ICML 2010.
    """
    return _fit(
        "mce",
        model,
        demo_states,
        features=features,
        horizon=horizon,
        iterations=iterations,
        learning_rate=learning_rate,
        l2=l2,
        tolerance=tolerance,
        progress=progress,
    )
