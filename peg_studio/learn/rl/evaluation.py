"""Greedy evaluation of a grid policy on the real env: success, hard violations, steps.

Success means the episode reached the goal without touching an obstacle; the
env's own step cap (`max_steps`, truncation) ends the other episodes. Every
method of an experiment is evaluated by this one function on the same map;
`success_probability` gives the same quantity exactly from the true model, so
that results can be compared without the trials' sampling noise.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, cast

import gymnasium as gym
import numpy as np
from gymnasium.spaces import Discrete
from numpy.typing import NDArray

from peg_studio.errors import ConfigError
from peg_studio.learn.rl.model import TabularModel
from peg_studio.progress import ProgressCallback, report

__all__ = ["Evaluation", "evaluate_policy", "success_probability"]

FrameHook = Callable[[gym.Env, int, int], None]
"""Called as `hook(env, trial, step)` after every reset and step (step 0 = after reset)."""


class GridEnv(Protocol):
    """What an evaluation reads from a grid env (unwrapped): its states, goal and obstacles."""

    observation_space: Discrete
    goal_state: int
    obstacle_states: Collection[int]


@dataclass(frozen=True)
class Evaluation:
    """Outcome of `trials` greedy episodes; per-episode tuples in trial order."""

    successes: tuple[bool, ...]
    violations: tuple[bool, ...]
    steps: tuple[int, ...]
    returns: tuple[float, ...]

    @property
    def trials(self) -> int:
        return len(self.successes)

    @property
    def success_rate(self) -> float:
        return float(np.mean(self.successes))

    @property
    def violation_rate(self) -> float:
        return float(np.mean(self.violations))

    @property
    def mean_steps(self) -> float:
        """Mean episode length over all trials (failures included, capped ones at the cap)."""
        return float(np.mean(self.steps))

    def summary(self) -> dict[str, float | int]:
        """Python scalars, ready for JSON."""
        return {
            "trials": self.trials,
            "success_rate": self.success_rate,
            "violation_rate": self.violation_rate,
            "mean_steps": self.mean_steps,
            "mean_return": float(np.mean(self.returns)),
        }


def evaluate_policy(
    env: gym.Env,
    actions: Sequence[int] | NDArray[np.integer] | Callable[[Any], int],
    *,
    trials: int = 100,
    seed: int = 0,
    frame_hook: FrameHook | None = None,
    progress: ProgressCallback | None = None,
) -> Evaluation:
    """Run `trials` episodes of a greedy policy; trial i resets the env with `seed + i`.

    Parameters
    ----------
    env : gymnasium.Env
        A grid env (`peg_studio/GridWorld-v0`): its unwrapped form has
        `goal_state` and `obstacle_states`; its `max_steps` truncates.
    actions : array of int, or callable observation -> action
        The action per state (e.g. `QPolicy.actions`, `SafeReachPlan.actions`).
    trials, seed : int
    frame_hook : callable, optional
        For drawing rollouts (GIFs); see `FrameHook`.
    """
    if trials < 1:
        raise ConfigError(f"trials must be at least 1, got {trials}")
    grid = cast(GridEnv, env.unwrapped)
    policy = actions if callable(actions) else np.asarray(actions, dtype=np.int64)
    if not callable(policy) and policy.shape != (grid.observation_space.n,):
        raise ConfigError(
            f"the policy has {policy.shape[0] if policy.ndim else 0} actions but the map has "
            f"{grid.observation_space.n} states; was it trained on another task?"
        )
    successes, violations, steps, returns = [], [], [], []
    for trial in range(trials):
        observation, _ = env.reset(seed=seed + trial)
        if frame_hook is not None:
            frame_hook(env, trial, 0)
        total, count = 0.0, 0
        while True:
            action = int(policy(observation) if callable(policy) else policy[observation])
            observation, reward, terminated, truncated, _ = env.step(action)
            total += float(reward)
            count += 1
            if frame_hook is not None:
                frame_hook(env, trial, count)
            if terminated or truncated:
                break
        violated = int(observation) in grid.obstacle_states
        successes.append(bool(terminated and int(observation) == grid.goal_state))
        violations.append(bool(violated))
        steps.append(count)
        returns.append(total)
        report(progress, trial + 1, trials, "evaluation trials")
    return Evaluation(tuple(successes), tuple(violations), tuple(steps), tuple(returns))


def success_probability(
    model: TabularModel, actions: Sequence[int] | NDArray[np.integer], max_steps: int
) -> float:
    """The exact probability that `actions` reach the goal, obstacle-free, within `max_steps`.

    The distribution over states is pushed through the policy's Markov chain
    step by step; mass entering the goal is counted and removed, mass entering an
    obstacle is removed. What `evaluate_policy` estimates from trials, without noise.

    Examples
    --------
    >>> from peg_studio.worlds.grid.env import GridWorldEnv
    >>> model = TabularModel.from_env(GridWorldEnv(desc=("SG", "HF"), slip=0.4))
    >>> round(success_probability(model, [2, 0, 0, 0], max_steps=200), 6)  # (1-0.3)/(1-0.2)
    0.875
    """
    table = np.asarray(actions, dtype=np.int64)
    if table.shape != (model.n_states,):
        raise ConfigError(
            f"the policy has {table.size} actions but the model has {model.n_states} states"
        )
    if max_steps < 1:
        raise ConfigError(f"max_steps must be at least 1, got {max_steps}")
    chain = model.transitions[np.arange(model.n_states), table]
    ends = np.zeros(model.n_states, dtype=bool)
    ends[list(model.obstacle_states)] = True
    ends[model.goal_state] = True
    mass = np.zeros(model.n_states)
    mass[model.start_state] = 1.0
    reached = 0.0
    for _ in range(max_steps):
        mass = mass @ chain
        reached += mass[model.goal_state]
        mass[ends] = 0.0
    return float(reached)
