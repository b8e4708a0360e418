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

Both fits maximise one concave objective, `theta @ demo_counts - E_start[V_0]
- l2 / 2 * |theta|^2` (`V_0` = MaxEnt's `log Z_0` or MCE's soft value): the
demonstrations' mean log-likelihood for MaxEnt, the dual of the causal-entropy
program for MCE. Its gradient is `demo_counts - expected_counts - l2 * theta`.
For MaxEnt the expected counts are taken under the trajectory distribution
`P(path) ~ prod T * exp(sum r)` itself, where an action and its outcome are
drawn together in proportion to `T(s, a, s') Z(s')`; Ziebart 2008's Algorithm 1
instead runs the local action probabilities on the true dynamics, which on
stochastic dynamics is not the gradient of any objective (an L-BFGS line
search on it fails within a few steps). `l2 > 0` makes the optimum unique: the
indicator features are sums of one-hot ones, and states no demonstration can
reach carry no signal. The fit runs L-BFGS until the gradient's max-norm is at
most `tolerance`; as the objective is `l2`-strongly concave, `theta` is then
within `sqrt(k) * tolerance / l2` of the optimum (2-norm, k features).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from peg_studio.errors import ConfigError, ConvergenceError
from peg_studio.learn.rl.model import TabularModel
from peg_studio.progress import ProgressCallback, report

__all__ = [
    "IRL_L2",
    "IRL_TOLERANCE",
    "IRLObjective",
    "IRLResult",
    "expected_state_visits",
    "grid_features",
    "maxent_irl",
    "mce_irl",
    "soft_policy",
]

Method = Literal["maxent", "mce"]
IRL_TOLERANCE = 1e-6
"""The fits' default stopping point: max-norm of the objective's gradient."""
IRL_L2 = 0.01
"""The fits' default L2 penalty; of 0.001-10 on the 8x8 grid, best for MCE, near it for MaxEnt."""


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
    return np.asarray(np.squeeze(peak, axis=axis) + np.log(np.sum(np.exp(x - peak), axis=axis)))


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


def _forward(
    model: TabularModel,
    sparse: tuple[np.ndarray, np.ndarray],
    method: Method,
    policies: np.ndarray,
    values: np.ndarray,
    start_distribution: np.ndarray,
) -> np.ndarray:
    """Expected visits of every state under the fitted model's own trajectory distribution."""
    successors, log_probs = sparse
    n = model.n_states
    alive = ~model.terminal
    occupancy: np.ndarray = np.asarray(start_distribution, dtype=np.float64).copy()
    visits = occupancy.copy()
    for step in range(values.shape[0] - 1):
        if method == "maxent":
            # Action and outcome together, in proportion to T(s, a, s') Z_{t+1}(s').
            joint = log_probs + values[step + 1][successors]
            moves = np.exp(joint - _logsumexp(joint.reshape(n, -1), axis=1)[:, None, None])
        else:
            moves = policies[step][:, :, None] * np.exp(log_probs)
        flow = (occupancy * alive)[:, None, None] * moves
        occupancy = np.bincount(successors.ravel(), weights=flow.ravel(), minlength=n)
        visits += occupancy
    return visits


def expected_state_visits(
    model: TabularModel,
    rewards: np.ndarray,
    horizon: int,
    method: Method,
    start_distribution: np.ndarray,
) -> np.ndarray:
    """Expected visits of every state under the soft-optimal model, shape (n_states,).

    MCE: the soft policy on the true dynamics. MaxEnt: the trajectory
    distribution `P(path) ~ prod T * exp(sum r)`, whose expected feature counts
    are the gradient of `log Z`.
    """
    sparse = _sparse_transitions(model)
    policies, values = soft_policy(model, rewards, horizon, method, sparse=sparse)
    return _forward(model, sparse, method, policies, values, start_distribution)


class IRLObjective:
    """The regularised objective of both fits and its gradient, for one model and demo set.

    `value_and_gradient(theta)` costs one backward and one forward pass,
    O(horizon * n_states * n_actions * outcomes).
    """

    def __init__(
        self,
        method: Method,
        model: TabularModel,
        demo_states: Sequence[Sequence[int]],
        *,
        features: np.ndarray | None = None,
        horizon: int | None = None,
        l2: float = IRL_L2,
    ) -> None:
        if method not in ("maxent", "mce"):
            raise ConfigError(f"unknown IRL method {method!r}; choose maxent or mce")
        if not demo_states:
            raise ConfigError("IRL needs at least one demonstration")
        if l2 < 0:
            raise ConfigError(f"l2 must be at least 0, got {l2}")
        features = grid_features(model) if features is None else np.asarray(features, float)
        if features.shape[0] != model.n_states:
            raise ConfigError(
                f"features have {features.shape[0]} rows but the model has {model.n_states} states"
            )
        demos = [np.asarray(states, dtype=np.int64) for states in demo_states]
        for index, states in enumerate(demos):
            if states.size == 0 or states.min() < 0 or states.max() >= model.n_states:
                raise ConfigError(
                    f"demonstration {index} is empty or visits a state outside "
                    f"0..{model.n_states - 1}"
                )
        self.method: Method = method
        self.model = model
        self.features = features
        self.horizon = horizon or max(len(states) for states in demos)
        self.l2 = l2
        self.demo_counts = np.mean(
            [features[states[: self.horizon]].sum(axis=0) for states in demos], axis=0
        )
        self.start = np.bincount([states[0] for states in demos], minlength=model.n_states) / len(
            demos
        )
        self.sparse = _sparse_transitions(model)

    def expected_counts(self, theta: np.ndarray) -> tuple[np.ndarray, float]:
        """Expected feature counts at `theta` and `E_start[V_0]`."""
        policies, values = soft_policy(
            self.model, self.features @ theta, self.horizon, self.method, sparse=self.sparse
        )
        visits = _forward(self.model, self.sparse, self.method, policies, values, self.start)
        return visits @ self.features, float(self.start @ values[0])

    def value_and_gradient(self, theta: np.ndarray) -> tuple[float, np.ndarray]:
        """The objective at `theta` (to maximise) and its gradient."""
        expected, start_value = self.expected_counts(theta)
        value = float(theta @ self.demo_counts) - start_value - 0.5 * self.l2 * float(theta @ theta)
        return value, self.demo_counts - expected - self.l2 * theta


@dataclass(frozen=True, eq=False)
class IRLResult:
    """A fitted reward and how the fit ended.

    `iterations` are L-BFGS steps and `evaluations` objective evaluations (a
    backward and a forward pass each); `gradient_norm` is the max-norm of the
    regularised objective's gradient at `theta` (at most the tolerance).
    `feature_gap` is the max-norm of (demo - expected) feature counts, which at
    the optimum equals `l2 * max|theta|`, not 0.
    """

    method: str
    rewards: np.ndarray
    theta: np.ndarray
    objective: float
    iterations: int
    evaluations: int
    gradient_norm: float
    feature_gap: float
    horizon: int


def maximize_lbfgs(
    value_and_gradient: Callable[[np.ndarray], tuple[float, np.ndarray]],
    theta: np.ndarray,
    *,
    tolerance: float,
    max_iterations: int,
    memory: int = 10,
    progress: ProgressCallback | None = None,
    label: str = "L-BFGS",
) -> tuple[np.ndarray, float, np.ndarray, int, int]:
    """L-BFGS ascent with a backtracking (Armijo) line search until max|gradient| <= tolerance.

    Returns `(theta, value, gradient, iterations, evaluations)`. Raises
    `ConvergenceError` when `max_iterations` pass first or no step makes progress.
    Nocedal & Wright, *Numerical Optimization*, 2nd ed., Algorithm 7.4 and 3.1.
    """
    theta = np.asarray(theta, dtype=np.float64).copy()
    value, gradient = value_and_gradient(theta)
    evaluations = 1
    steps: list[np.ndarray] = []
    changes: list[np.ndarray] = []
    iterations = 0
    while (norm := float(np.max(np.abs(gradient)))) > tolerance:
        if iterations == max_iterations:
            raise ConvergenceError(
                f"{label}: gradient max-norm {norm:.2e} after {max_iterations} steps, above the "
                f"tolerance {tolerance:g}; raise max_iterations or loosen the tolerance"
            )
        # Two-loop recursion: direction = (approximate inverse Hessian) @ gradient, uphill.
        direction = gradient.copy()
        alphas: list[float] = []
        for s, y in zip(reversed(steps), reversed(changes), strict=True):
            alpha = float(s @ direction) / float(s @ y)
            direction -= alpha * y
            alphas.append(alpha)
        if steps:
            direction *= float(steps[-1] @ changes[-1]) / float(changes[-1] @ changes[-1])
        else:
            direction /= float(np.linalg.norm(gradient))
        for (s, y), alpha in zip(zip(steps, changes, strict=True), reversed(alphas), strict=True):
            direction += s * (alpha - float(y @ direction) / float(s @ y))
        slope = float(gradient @ direction)
        size = 1.0
        for _ in range(60):
            trial = theta + size * direction
            trial_value, trial_gradient = value_and_gradient(trial)
            evaluations += 1
            if np.isfinite(trial_value) and trial_value >= value + 1e-4 * size * slope:
                break
            size /= 2
        else:
            raise ConvergenceError(
                f"{label}: no step improves the objective at gradient max-norm {norm:.2e} "
                f"(tolerance {tolerance:g}); loosen the tolerance"
            )
        step, change = trial - theta, gradient - trial_gradient
        # The curvature condition: keep only pairs that keep the inverse Hessian positive.
        if float(step @ change) > 1e-12 * float(np.linalg.norm(step) * np.linalg.norm(change)):
            steps.append(step)
            changes.append(change)
            if len(steps) > memory:
                steps.pop(0)
                changes.pop(0)
        theta, value, gradient = trial, trial_value, trial_gradient
        iterations += 1
        report(progress, iterations, max_iterations, label)
    return theta, value, gradient, iterations, evaluations


def _fit(
    method: Method,
    model: TabularModel,
    demo_states: Sequence[Sequence[int]],
    *,
    features: np.ndarray | None,
    horizon: int | None,
    l2: float,
    tolerance: float,
    max_iterations: int,
    progress: ProgressCallback | None,
) -> IRLResult:
    objective = IRLObjective(method, model, demo_states, features=features, horizon=horizon, l2=l2)
    theta, value, gradient, iterations, evaluations = maximize_lbfgs(
        objective.value_and_gradient,
        np.zeros(objective.features.shape[1]),
        tolerance=tolerance,
        max_iterations=max_iterations,
        progress=progress,
        label=f"{method} IRL",
    )
    return IRLResult(
        method=method,
        rewards=objective.features @ theta,
        theta=theta,
        objective=value,
        iterations=iterations,
        evaluations=evaluations,
        gradient_norm=float(np.max(np.abs(gradient))),
        feature_gap=float(np.max(np.abs(gradient + l2 * theta))),
        horizon=objective.horizon,
    )


def maxent_irl(
    model: TabularModel,
    demo_states: Sequence[Sequence[int]],
    *,
    features: np.ndarray | None = None,
    horizon: int | None = None,
    l2: float = IRL_L2,
    tolerance: float = IRL_TOLERANCE,
    max_iterations: int = 5000,
    progress: ProgressCallback | None = None,
) -> IRLResult:
    """Maximum-entropy IRL: the reward under which the demonstrations are most likely.

    Parameters are those of `mce_irl`.

    References
    ----------
    B. D. Ziebart et al., "Maximum entropy inverse reinforcement learning", AAAI 2008
    (the stochastic-dynamics model, eq. 4, maximised exactly).
    """
    return _fit(
        "maxent",
        model,
        demo_states,
        features=features,
        horizon=horizon,
        l2=l2,
        tolerance=tolerance,
        max_iterations=max_iterations,
        progress=progress,
    )


def mce_irl(
    model: TabularModel,
    demo_states: Sequence[Sequence[int]],
    *,
    features: np.ndarray | None = None,
    horizon: int | None = None,
    l2: float = IRL_L2,
    tolerance: float = IRL_TOLERANCE,
    max_iterations: int = 5000,
    progress: ProgressCallback | None = None,
) -> IRLResult:
    """Maximum-causal-entropy IRL: the soft-optimal policy that matches the demonstrations' counts.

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
    l2 : float
        L2 penalty `l2 / 2 * |theta|^2`; above 0 it makes the optimum unique.
    tolerance : float
        Stop when the gradient's max-norm is at most this.
    max_iterations : int
        L-BFGS step cap; reaching it raises `ConvergenceError`.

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
        l2=l2,
        tolerance=tolerance,
        max_iterations=max_iterations,
        progress=progress,
    )
