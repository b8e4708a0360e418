"""Gym wrappers that give the car env a reward (learned or expert) and end its episodes
on a hard-spec violation or on the goal, judged live from each step's STL signals.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import gymnasium

from peg_studio.errors import ConfigError
from peg_studio.learn.car_reward_model import CarRewardModel
from peg_studio.task_monitor import TaskMonitor

if TYPE_CHECKING:
    from peg_studio.tasks import Task

__all__ = ["ExpertRewardWrapper", "LearnedRewardWrapper"]


class _SpecRewardWrapper(gymnasium.Wrapper):
    """Replaces the env's reward; ends an episode on a hard violation (with `-penalty`)
    or on the goal; marks `info["hard_violation"]` and `info["goal_reached"]`.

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
        step_cost: float = 0.0,
        goal_event: str | None = None,
    ) -> None:
        super().__init__(env)
        if penalty < 0 or step_cost < 0:
            raise ConfigError(
                f"the penalty and the step cost must be >= 0, got {penalty} and {step_cost}"
            )
        self.judge = judge
        self.penalty = float(penalty)
        self.step_cost = float(step_cost)
        self.goal_event = goal_event

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        observation, info = self.env.reset(**kwargs)
        self.judge.reset(info.get("params"))
        signals = info.get("signals")
        if signals is not None:
            self.judge.update(signals)
        self._start(signals)
        return observation, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        observation, _, terminated, truncated, info = self.env.step(action)
        signals = info["signals"]
        violated, reached = self.judge.update(signals)
        if self.goal_event is not None:
            reached = info.get("event") == self.goal_event
        reward = self._reward(signals, reached) - self.step_cost
        if violated:
            reward += self._violation_reward()
        info["hard_violation"] = violated
        info["goal_reached"] = reached and not violated
        return observation, float(reward), terminated or violated or reached, truncated, info

    def _start(self, signals: Mapping[str, float] | None) -> None:
        raise NotImplementedError

    def _reward(self, signals: Mapping[str, float], reached: bool) -> float:
        raise NotImplementedError

    def _violation_reward(self) -> float:
        return -self.penalty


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
        super().__init__(env, judge, penalty, step_cost, goal_event)
        self.model = model
        self.scale = float(scale)
        self.forfeit = forfeit
        self.goal_bonus = float(goal_bonus)
        self._start_value = self._previous = 0.0

    def _start(self, signals: Mapping[str, float] | None) -> None:
        value = self.model.predict_signals(signals) if signals is not None else 0.0
        self._start_value = self._previous = value

    def _reward(self, signals: Mapping[str, float], reached: bool) -> float:
        current = self.model.predict_signals(signals)
        progress, self._previous = current - self._previous, current
        return self.scale * progress + (self.goal_bonus if reached else 0.0)

    def _violation_reward(self) -> float:
        taken_back = self.scale * (self._previous - self._start_value) if self.forfeit else 0.0
        return -self.penalty - taken_back


class ExpertRewardWrapper(_SpecRewardWrapper):
    """A hand-written reward, as the paper's expert reward on the MiR100 robot:
    progress in distance to the goal, a penalty for coming closer to obstacles than
    `clearance` (beyond the hard margin), `power_weight` times the `power` signal (the
    robot's motors; 0 for the car, which has none), a bonus on reaching the goal, and the
    same `-penalty` and termination on a hard violation as the learned reward.
    """

    def __init__(
        self,
        env: gymnasium.Env[Any, Any],
        penalty: float = 50.0,
        *,
        task: Task | None = None,
        judge: TaskMonitor | None = None,
        progress_weight: float = 1.0,
        clearance: float = 4.0,
        clearance_weight: float = 0.5,
        goal_bonus: float = 50.0,
        step_cost: float = 0.0,
        power_weight: float = 0.0,
        goal_event: str | None = None,
    ) -> None:
        judge = judge if judge is not None else TaskMonitor(_need_task(task))
        super().__init__(env, judge, penalty, step_cost, goal_event)
        self.power_weight = power_weight
        self.progress_weight = progress_weight
        self.clearance = clearance
        self.clearance_weight = clearance_weight
        self.goal_bonus = goal_bonus
        self._previous = 0.0

    def _start(self, signals: Mapping[str, float] | None) -> None:
        self._previous = float(signals["d_goal"]) if signals is not None else 0.0

    def _reward(self, signals: Mapping[str, float], reached: bool) -> float:
        d_goal = float(signals["d_goal"])
        reward = self.progress_weight * (self._previous - d_goal)
        self._previous = d_goal
        reward -= self.clearance_weight * max(0.0, self.clearance - float(signals["d_obs"]))
        if self.power_weight:
            reward -= self.power_weight * float(signals["power"])
        return reward + (self.goal_bonus if reached else 0.0)


def _need_task(task: Task | None) -> Task:
    if task is None:
        raise ConfigError("a reward wrapper needs the task (its hard specs end episodes)")
    return task
