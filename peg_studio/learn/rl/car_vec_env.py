"""The car as PPO sees it (`make_car_env`), n envs stepped in one call: an SB3 `VecEnv`.

`CarBatch` moves every car in a few numpy operations, `BatchTaskMonitor`
judges them all with one robustness call per spec, and the reward (learned
or expert) is evaluated for the whole batch at once; the per-env wrapper stack
(`make_car_env` in `DummyVecEnv`) costs a Python pass per env and step through
gymnasium wrappers, the STL monitors and the reward model. Episode i of env k
is the episode `make_car_env`'s env would drive with the same seed and actions
(tests/learn/test_car_vec_env.py). Finished envs reset at once, with SB3's
`terminal_observation` and `TimeLimit.truncated` in their infos. With `starts` (states
the demonstrations drove through) a `start_share` of the episodes begin at one of them
instead of at the task's start, so the later parts of the route are trained from the
first rollouts on (a reverse curriculum, as the grid's learner starts half its episodes
from demonstrated cells).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import gymnasium
import numpy as np
from numpy.typing import NDArray
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from peg_studio.errors import ConfigError
from peg_studio.learn.batch_monitor import BatchTaskMonitor
from peg_studio.learn.car_reward_wrappers import RewardTerms, check_costs
from peg_studio.learn.rl.car_wrappers import CarObservationScale

if TYPE_CHECKING:
    from peg_studio.tasks import Task

__all__ = ["CarVecEnv", "run_episodes"]


class CarVecEnv(VecEnv):
    """The car envs of `task` as a batch of `cars` (the car world's `CarBatch`, from its env's
    `batch(n)`, with the episode cap as the env's `max_steps`), with reward `terms` (built
    for as many envs), the hard-violation `penalty` and `step_cost`, and the gear kept
    forward when `forward_only` (the policy's action is then [longitudinal, steering])."""

    def __init__(
        self,
        task: Task,
        cars: Any,
        terms: RewardTerms,
        *,
        penalty: float,
        step_cost: float,
        forward_only: bool,
        starts: NDArray[np.float64] | None = None,
        start_share: float = 0.0,
    ) -> None:
        check_costs(penalty, step_cost)
        if not 0.0 <= start_share <= 1.0:
            raise ConfigError(
                f"the share of demonstration starts must be in [0, 1], got {start_share}"
            )
        if starts is not None and not len(starts):
            starts = None  # no drives given: every episode from the task's start
        if starts is not None and (starts.ndim != 2 or starts.shape[1] != cars.state.shape[1]):
            raise ConfigError(
                f"demonstration starts must be car states, rows of {cars.state.shape[1]}; "
                f"got shape {starts.shape}"
            )
        self.starts = starts
        self.start_share = float(start_share)
        self._start_rng = np.random.default_rng()
        self.cars = cars
        n = cars.n
        self.terms = terms
        self.penalty, self.step_cost = float(penalty), float(step_cost)
        self.forward_only = forward_only
        self.scale = CarObservationScale(self.cars.config, self.cars.width, self.cars.height)
        params = {"width": self.cars.width, "height": self.cars.height}
        self.judge = BatchTaskMonitor(task, n, params)
        self.render_mode = None
        actions = 2 if forward_only else 3
        action_space = gymnasium.spaces.Box(-1.0, 1.0, shape=(actions,), dtype=np.float32)
        super().__init__(n, self.scale.space(), action_space)
        self._actions = np.zeros((n, 3), dtype=np.float32)

    def _start(self, rows: NDArray[np.int64], seeds: Sequence[int | None]) -> None:
        self.cars.reset(rows.tolist(), seeds)
        if self.starts is not None and self.start_share > 0:
            placed = rows[self._start_rng.random(len(rows)) < self.start_share]
            if len(placed):
                chosen = self._start_rng.integers(len(self.starts), size=len(placed))
                self.cars.place(placed.tolist(), self.starts[chosen])
        self.judge.reset(rows.tolist())
        signals = self.cars.signals()
        self.judge.update(signals, rows)
        self.terms.start(signals, rows)

    def reset(self) -> NDArray[np.float32]:
        if self._seeds[0] is not None:
            self._start_rng = np.random.default_rng(self._seeds[0])
        self._start(np.arange(self.num_envs), self._seeds)
        self._reset_seeds()
        self._reset_options()
        return self.scale(self.cars.observations())

    def step_async(self, actions: NDArray[Any]) -> None:
        actions = np.clip(np.asarray(actions, dtype=np.float32), -1.0, 1.0)
        if self.forward_only:
            self._actions[:, :2] = actions
            self._actions[:, 2] = 1.0
        else:
            self._actions[:] = actions

    def step_wait(
        self,
    ) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.bool_], list[dict[str, Any]]]:
        events = self.cars.step(self._actions)
        signals = self.cars.signals()
        violated, reached = self.judge.update(signals)
        rewards = self.terms.step(signals, reached) - self.step_cost
        rewards += np.where(violated, self.terms.violation() - self.penalty, 0.0)
        terminated = (events != 0) | violated | reached
        truncated = ~terminated & (self.cars.t >= self.cars.max_steps)
        dones = terminated | truncated
        observations = self.scale(self.cars.observations())
        infos: list[dict[str, Any]] = [
            {"hard_violation": bool(v), "goal_reached": bool(r and not v)}
            for v, r in zip(violated, reached, strict=True)
        ]
        finished = np.flatnonzero(dones)
        if len(finished):
            for row in finished:
                infos[row]["terminal_observation"] = observations[row].copy()
                infos[row]["TimeLimit.truncated"] = bool(truncated[row])
            self._start(finished, [None] * len(finished))
            observations[finished] = self.scale(self.cars.observations()[finished])
        return observations, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        """Nothing to release: the cars are arrays."""

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self, attr_name)] * len(list(self._get_indices(indices)))

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **kwargs: Any
    ) -> list[Any]:
        method = getattr(self, method_name)
        return [method(*method_args, **kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(
        self, wrapper_class: type[gymnasium.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        return [False] * len(list(self._get_indices(indices)))


def run_episodes(
    env: CarVecEnv, act: Callable[[NDArray[np.float32]], NDArray[Any]], seeds: Sequence[int]
) -> tuple[NDArray[np.bool_], NDArray[np.bool_], NDArray[np.float64], NDArray[np.int64]]:
    """One episode per car of `env` (as many as `seeds`), car i reset with `seeds[i]`, under
    the batch policy `act(observations) -> actions`; each car's (success, violated, return,
    steps) of its first episode, as `rollout_policy` counts them."""
    if len(seeds) != env.num_envs:
        raise ConfigError(f"{env.num_envs} cars need {env.num_envs} seeds, got {len(seeds)}")
    env._seeds = list(seeds)
    observations: NDArray[np.float32] = env.reset()
    n = env.num_envs
    running = np.ones(n, dtype=bool)
    success, violated = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
    returns, steps = np.zeros(n), np.zeros(n, dtype=np.int64)
    while running.any():
        env.step_async(act(observations))
        observations, rewards, dones, infos = env.step_wait()
        returns[running] += rewards[running]
        steps[running] += 1
        for row in np.flatnonzero(running & dones):
            violated[row] = infos[row]["hard_violation"]
            success[row] = infos[row]["goal_reached"] and not violated[row]
        running &= ~dones
    return success, violated, returns, steps
