"""The optimum: value iteration on the true model for the probability of a safe arrival.

No learner can beat this policy on the success rate the experiments measure
(reach the goal without touching an obstacle), so it is the reference line of
every grid result.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from peg_studio.learn.rl.model import TabularModel

__all__ = ["SafeReachPlan", "plan_safe_reach"]


@dataclass(frozen=True, eq=False)
class SafeReachPlan:
    """Value iteration's answer.

    Attributes
    ----------
    success_probability : ndarray, shape (n_states,)
        Optimal probability of reaching the goal without touching an obstacle.
    expected_steps : ndarray, shape (n_states,)
        Expected steps to the end of the episode under `actions` (inf where
        it never ends).
    actions : ndarray of int, shape (n_states,)
        An optimal action per state; among actions of equal success
        probability, the one ending the episode soonest.
    iterations : int
    """

    success_probability: NDArray[np.float64]
    expected_steps: NDArray[np.float64]
    actions: NDArray[np.intp]
    iterations: int


def plan_safe_reach(
    model: TabularModel, *, tolerance: float = 1e-10, max_iterations: int = 100_000
) -> SafeReachPlan:
    """Maximize P(reach goal before any obstacle) by value iteration on `model`.

    `V(goal) = 1`, `V(obstacle) = 0`, `V(s) = max_a sum_s' T(s, a, s') V(s')`,
    iterated from 0 until the largest change is below `tolerance` (this is
    the least fixed point, i.e. the reachability probability). Ties between
    optimal actions are broken by a second value iteration that minimizes the
    expected number of steps, so the policy does not wander where several
    moves are equally safe.

    Examples
    --------
    A corridor 0 - 1 - 2 with the goal at 2 and no slip: moving right is certain.

    >>> t = np.zeros((3, 2, 3))
    >>> t[0, 0, 0] = t[1, 0, 0] = t[2, :, 2] = 1.0   # action 0: left
    >>> t[0, 1, 1] = t[1, 1, 2] = 1.0               # action 1: right
    >>> plan = plan_safe_reach(TabularModel(t, 0, 2, frozenset()))
    >>> plan.success_probability.tolist(), plan.actions[:2].tolist()
    ([1.0, 1.0, 1.0], [1, 1])

    References
    ----------
    C. Baier and J.-P. Katoen, *Principles of Model Checking*, MIT Press 2008, §10.6.
    """
    t = model.transitions
    terminal = model.terminal
    goal = np.zeros(model.n_states)
    goal[model.goal_state] = 1.0
    value = goal.copy()
    iterations = 0
    while iterations < max_iterations:
        iterations += 1
        new = np.where(terminal, goal, (t @ value).max(axis=1))
        change = np.max(np.abs(new - value))
        value = new
        if change < tolerance:
            break
    q = t @ value
    optimal = q >= q.max(axis=1, keepdims=True) - 1e-9

    # Second pass: fewest expected steps among the optimal actions (stochastic shortest path).
    steps = np.zeros(model.n_states)
    cap = 100.0 * model.n_states
    for _ in range(max_iterations):
        cost = np.where(optimal, 1.0 + t @ steps, np.inf)
        new = np.where(terminal, 0.0, np.minimum(cost.min(axis=1), cap))
        change = np.max(np.abs(new - steps))
        steps = new
        if change < tolerance:
            break
    cost = np.where(optimal, 1.0 + t @ steps, np.inf)
    actions = np.argmin(cost, axis=1)
    steps = np.where(steps >= cap, np.inf, steps)
    return SafeReachPlan(
        success_probability=value, expected_steps=steps, actions=actions, iterations=iterations
    )
