"""The highway's training rewards, as gym wrappers judged live from each step's STL signals.

Both end an episode on a hard violation (the speed limit, the safe distance) with
`-penalty`, take the same penalty for a collision or leaving the road, and mark
`info["hard_violation"]` and, at the episode's end, `info["all_satisfied"]` (every spec,
the soft lane-keeping one too, held).

- `LearnedHighwayReward`: `scale * R(s)` per step, R the reward model fitted to the
  scored demonstrations (`peg_studio.learn.car_reward.fit_car_reward` on the
  highway's signals): states like those of the well-scored drives pay.
- `ExpertHighwayReward`: hand-written (ours): speed up to the limit, minus the squared
  lane offset in lane tolerances, minus a headway term inside twice d_safe.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import gymnasium

from peg_studio.errors import ConfigError
from peg_studio.task_monitor import TaskMonitor

if TYPE_CHECKING:
    from peg_studio.tasks import Task

__all__ = ["REWARD_FEATURES", "ExpertHighwayReward", "LearnedHighwayReward"]

FAILURES = ("collision", "left_road")
"""The env's events that cost the penalty too: ending the episode early must not pay."""
REWARD_FEATURES = ("d_lane", "v", "safety_flag", "t")
"""The signals the learned reward model is a function of: the ones the task's specs read, and
the time, along which the ramp targets grow (without it a late state of a middling drive
outweighs a typical one of a good drive; docs/method.md §4.4)."""


class _JudgedReward(gymnasium.Wrapper):
    def __init__(self, env: gymnasium.Env[Any, Any], task: Task, penalty: float) -> None:
        super().__init__(env)
        if penalty < 0:
            raise ConfigError(f"the penalty must be >= 0, got {penalty}")
        self.judge = TaskMonitor(task)
        self.penalty = float(penalty)
        self._params: Mapping[str, float] = {}

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        observation, info = self.env.reset(**kwargs)
        self._params = info["params"]
        self.judge.reset(self._params)
        self.judge.update(info["signals"])
        return observation, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        observation, _, terminated, truncated, info = self.env.step(action)
        signals = info["signals"]
        violated, _ = self.judge.update(signals)
        failed = violated or info["event"] in FAILURES
        reward = self._reward(signals) - (self.penalty if failed else 0.0)
        info["hard_violation"] = violated
        done = terminated or truncated or violated
        info["all_satisfied"] = done and all(v is not None and v >= 0 for v in self.judge.values)
        return observation, float(reward), terminated or violated, truncated, info

    def _reward(self, signals: Mapping[str, float]) -> float:
        raise NotImplementedError


class LearnedHighwayReward(_JudgedReward):
    """`scale * R(s')` per step, R the fitted reward model, `-penalty` on a hard violation.

    Scale 10 (ours): R moves by only 0.03-0.08 over a foot of lane offset; at scale 1 PPO
    kept the hard specs but not the lane (docs/results/highway.md)."""

    def __init__(
        self,
        env: gymnasium.Env[Any, Any],
        model: Any,
        task: Task,
        *,
        penalty: float = 100.0,
        scale: float = 10.0,
    ) -> None:
        super().__init__(env, task, penalty)
        self.model = model
        self.scale = float(scale)

    def _reward(self, signals: Mapping[str, float]) -> float:
        return self.scale * float(self.model.predict_signals(signals))


class ExpertHighwayReward(_JudgedReward):
    """Speed as a share of the limit (none above it), minus half the squared lane offset in
    lane tolerances (capped at 2), minus up to 1 for a gap under 2 d_safe."""

    def __init__(self, env: gymnasium.Env[Any, Any], task: Task, *, penalty: float = 100.0) -> None:
        super().__init__(env, task, penalty)

    def _reward(self, signals: Mapping[str, float]) -> float:
        p = self._params
        v, v_max = signals["v"], p["v_max"]
        speed = v / v_max if v <= v_max else 0.0
        offset = 0.5 * min((signals["d_lane"] / p["lane_tolerance"]) ** 2, 4.0)
        headway = max(0.0, 1.0 - signals["d_lead"] / (2 * p["d_safe"]))
        return speed - offset - headway
