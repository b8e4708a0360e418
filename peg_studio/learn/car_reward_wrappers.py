"""Gym wrappers that give the car env a reward (learned or expert) and end its episodes
on a hard-spec violation or on the goal, judged live from each step's STL signals.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import gymnasium
import numpy as np
from numpy.typing import NDArray

from peg_studio.errors import ConfigError
from peg_studio.learn.car_reward_model import CarRewardModel
from peg_studio.task_monitor import TaskMonitor

if TYPE_CHECKING:
    from peg_studio.tasks import Task

__all__ = [
    "EXPERT_DEFAULTS",
    "ExpertReward",
    "ExpertRewardWrapper",
    "LearnedReward",
    "LearnedRewardWrapper",
    "RewardTerms",
    "check_costs",
    "expert_reward",
]


Floats = NDArray[np.float64]
Signals = Mapping[str, Floats]
"""The STL signals of n envs: name -> one value per env."""


class LearnedReward:
    """The learned reward's terms for n envs at once: `scale` x progress in the learned reward,
    `R(s') - R(s)`, plus `goal_bonus` on reaching the goal (see `LearnedRewardWrapper`)."""

    def __init__(
        self, model: CarRewardModel, n: int, *, scale: float, forfeit: bool, goal_bonus: float
    ) -> None:
        self.model = model
        self.scale = float(scale)
        self.forfeit = forfeit
        self.goal_bonus = float(goal_bonus)
        self._start = np.zeros(n)
        self._previous = np.zeros(n)

    def _values(self, signals: Signals) -> Floats:
        return self.model.predict(np.column_stack([signals[name] for name in self.model.features]))

    def start(self, signals: Signals, rows: NDArray[np.int64]) -> None:
        """Episodes `rows` begin at the states `signals` describe (all n rows given)."""
        values = self._values(signals)
        self._start[rows] = self._previous[rows] = values[rows]

    def step(self, signals: Signals, reached: NDArray[np.bool_]) -> Floats:
        current = self._values(signals)
        progress, self._previous = current - self._previous, current
        return self.scale * progress + np.where(reached, self.goal_bonus, 0.0)

    def violation(self) -> Floats:
        """What a violation costs besides the penalty: the progress made, with `forfeit`."""
        return -self.scale * (self._previous - self._start) if self.forfeit else 0.0 * self._start


class ExpertReward:
    """The expert reward's terms for n envs at once (see `ExpertRewardWrapper`).

    `goal_distance(x, y)` measures the progress; None is the straight line (`d_goal`)."""

    def __init__(
        self,
        n: int,
        *,
        progress_weight: float,
        clearance: float,
        clearance_weight: float,
        goal_bonus: float,
        goal_distance: Callable[[Floats, Floats], Floats] | None = None,
        power_weight: float = 0.0,
    ) -> None:
        self.power_weight = power_weight
        self.progress_weight = progress_weight
        self.clearance = clearance
        self.clearance_weight = clearance_weight
        self.goal_bonus = goal_bonus
        self.goal_distance = goal_distance
        self._previous = np.zeros(n)

    def _distance(self, signals: Signals) -> Floats:
        if self.goal_distance is None:
            return np.asarray(signals["d_goal"], dtype=float)
        return self.goal_distance(signals["x"], signals["y"])

    def start(self, signals: Signals, rows: NDArray[np.int64]) -> None:
        self._previous[rows] = self._distance(signals)[rows]

    def step(self, signals: Signals, reached: NDArray[np.bool_]) -> Floats:
        distance = self._distance(signals)
        reward = self.progress_weight * (self._previous - distance)
        self._previous = distance
        d_obs = np.asarray(signals["d_obs"], dtype=float)
        reward -= self.clearance_weight * np.maximum(0.0, self.clearance - d_obs)
        if self.power_weight:
            reward -= self.power_weight * np.asarray(signals["power"], dtype=float)
        return reward + np.where(reached, self.goal_bonus, 0.0)

    def violation(self) -> Floats:
        return 0.0 * self._previous


RewardTerms = LearnedReward | ExpertReward
EXPERT_DEFAULTS: dict[str, float] = {
    "progress_weight": 1.0,
    "clearance": 4.0,
    "clearance_weight": 0.5,
    "power_weight": 0.0,
}
"""The expert reward's weights unless told otherwise (`ExpertRewardWrapper`'s defaults)."""
_ONE = np.zeros(1, dtype=np.int64)


class _SpecRewardWrapper(gymnasium.Wrapper):
    """Replaces the env's reward with `terms` (for one env); ends an episode on a hard
    violation (with `-penalty`) or on the goal; marks `info["hard_violation"]` and
    `info["goal_reached"]`.

    `step_cost` is taken every step, so that standing still short of the goal
    costs something and PPO does not settle there (ours). The goal is reached when
    every soft spec holds (the judge's verdict) or, with `goal_event`, when the env's
    `info["event"]` says so (a task whose soft specs include a preference besides the
    goal, as the robot's low power)."""

    def __init__(
        self,
        env: gymnasium.Env[Any, Any],
        judge: TaskMonitor,
        penalty: float,
        step_cost: float,
        terms: RewardTerms,
        goal_event: str | None = None,
    ) -> None:
        super().__init__(env)
        check_costs(penalty, step_cost)
        self.judge = judge
        self.penalty = float(penalty)
        self.step_cost = float(step_cost)
        self.terms = terms
        self.goal_event = goal_event

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        observation, info = self.env.reset(**kwargs)
        self.judge.reset(info.get("params"))
        signals = info.get("signals")
        if signals is not None:
            self.judge.update(signals)
            self.terms.start(_one(signals), _ONE)
        return observation, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        observation, _, terminated, truncated, info = self.env.step(action)
        signals = info["signals"]
        violated, reached = self.judge.update(signals)
        if self.goal_event is not None:
            reached = info.get("event") == self.goal_event
        reward = self.terms.step(_one(signals), np.array([reached]))[0] - self.step_cost
        if violated:
            reward += self.terms.violation()[0] - self.penalty
        info["hard_violation"] = violated
        info["goal_reached"] = reached and not violated
        return observation, float(reward), terminated or violated or reached, truncated, info


def check_costs(penalty: float, step_cost: float) -> None:
    if penalty < 0 or step_cost < 0:
        raise ConfigError(
            f"the penalty and the step cost must be >= 0, got {penalty} and {step_cost}"
        )


def _one(signals: Mapping[str, float]) -> Signals:
    return {name: np.array([value], dtype=float) for name, value in signals.items()}


class LearnedRewardWrapper(_SpecRewardWrapper):
    """Reward per step = `scale` x progress in the learned reward, `R(s') - R(s)`,
    minus `penalty` on a hard violation; the episode ends on the violation or the goal.

    An episode's return is then `scale * (R(s_T) - R(s_0))`, minus `penalty` if
    it violated a hard spec, plus `goal_bonus` if it reached the goal. With
    `forfeit=True` a violation also takes back the progress made so far, so
    every violating episode returns exactly `-penalty`. The goal bonus (the
    soft spec's counterpart of the hard specs' penalty) makes ending in the
    goal beat stopping where the regressed reward peaks a little short of it.
    `scale` sizes the learned reward (about [-1, 1]) against the penalty. All
    three are ours; on the car task (docs/results/car.md) scale 100 with
    forfeit made PPO stop short of the goal (0 % success); scale 300 without
    forfeit reached it in one tuning run (100 %) and parked at a bump left by
    the bad drives in the measured run (0 %).
    """

    def __init__(
        self,
        env: gymnasium.Env[Any, Any],
        model: CarRewardModel,
        penalty: float = 50.0,
        *,
        task: Task | None = None,
        judge: TaskMonitor | None = None,
        scale: float = 300.0,
        forfeit: bool = False,
        goal_bonus: float = 50.0,
        step_cost: float = 0.0,
        goal_event: str | None = None,
    ) -> None:
        judge = judge if judge is not None else TaskMonitor(_need_task(task))
        terms = LearnedReward(model, 1, scale=scale, forfeit=forfeit, goal_bonus=goal_bonus)
        super().__init__(env, judge, penalty, step_cost, terms, goal_event)


class ExpertRewardWrapper(_SpecRewardWrapper):
    """A hand-written reward, as the paper's expert reward on the MiR100 robot:
    progress towards the goal, a penalty for coming closer to obstacles than
    `clearance` (beyond the hard margin), `power_weight` times the `power` signal (the
    robot's motors; 0 for the car, which has none), a bonus on reaching the goal, and
    the same `-penalty` and termination on a hard violation as the learned reward.

    Progress is measured along the straight line to the goal, or with `path=True`
    (ours) along the shortest path that keeps `clearance` from the obstacles
    (`GoalPathDistance`). With a penalty of 50, PPO paid for straight-line progress
    parked in front of the obstacle on 2 of 5 seeds, and the path did not stop it
    parking on seed 2; with the car's penalty of 0 (`CarTrainingConfig`) the straight
    line reached the goal on 5 of 5 (docs/results/car.md), so it stays the default.
    """

    def __init__(
        self,
        env: gymnasium.Env[Any, Any],
        penalty: float = 50.0,
        *,
        task: Task | None = None,
        judge: TaskMonitor | None = None,
        goal_bonus: float = 50.0,
        step_cost: float = 0.0,
        path: bool = False,
        goal_event: str | None = None,
        **weights: float,
    ) -> None:
        judge = judge if judge is not None else TaskMonitor(_need_task(task))
        terms = expert_reward(1, env.unwrapped, goal_bonus=goal_bonus, path=path, **weights)
        super().__init__(env, judge, penalty, step_cost, terms, goal_event)


def expert_reward(
    n: int, car: Any, *, goal_bonus: float, path: bool = False, **weights: float
) -> ExpertReward:
    """The expert reward's terms for n cars like `car` (an unwrapped car env, which gives
    `goal_path_distance`); `weights` override `EXPERT_DEFAULTS` (progress_weight,
    clearance, clearance_weight, power_weight)."""
    unknown = set(weights) - set(EXPERT_DEFAULTS)
    if unknown:
        raise ConfigError(
            f"unknown expert reward weights {sorted(unknown)}; valid: {sorted(EXPERT_DEFAULTS)}"
        )
    chosen = {**EXPERT_DEFAULTS, **weights}
    distance = car.goal_path_distance(chosen["clearance"]) if path else None
    return ExpertReward(n, **chosen, goal_bonus=goal_bonus, goal_distance=distance)


def _need_task(task: Task | None) -> Task:
    if task is None:
        raise ConfigError("a reward wrapper needs the task (its hard specs end episodes)")
    return task
