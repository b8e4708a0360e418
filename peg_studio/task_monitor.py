"""Live robustness of a task's specifications over one episode, and the verdicts it implies.

One `TaskMonitor` serves everything that watches an episode while it runs: the
Record scene's specification panel and the reward wrappers that end a training
episode on a hard violation or at the goal. Each spec has a `PrefixMonitor`
(`peg_studio.stl`), so a step costs the same per spec however long the episode,
nested formulas such as `G(p -> F[0,50] q)` and `G(p -> F q)` included.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, NamedTuple

from peg_studio.errors import PegError
from peg_studio.stl import PrefixMonitor

if TYPE_CHECKING:
    from peg_studio.tasks import Task

__all__ = ["TaskMonitor", "Verdict"]


class Verdict(NamedTuple):
    """What the episode so far says: a hard spec is violated, the goal is reached."""

    hard_violated: bool
    goal_reached: bool


class TaskMonitor:
    """The robustness at t = 0 of each spec of `task` on the episode so far, one step at a time.

    `values[j]` belongs to `task.specs[j]` (None until the first sample). A hard
    violation is a hard spec whose value is below 0; the goal is reached once
    every soft spec's value is >= 0 (for the car: `F(d_goal < 1)` held once)
    *(ours)*. `dt` is the sim seconds per step, as the session records it, so
    that time bounds mean what they mean when the recording is scored.

    >>> from peg_studio.tasks import load_task
    >>> monitor = TaskMonitor(load_task("grid-5x5"))
    >>> monitor.reset({"T_goal": 8})
    >>> monitor.update({"d_obs": 2.0, "d_goal": 3.0})
    Verdict(hard_violated=False, goal_reached=False)
    >>> monitor.update({"d_obs": 2.0, "d_goal": 0.0})
    Verdict(hard_violated=False, goal_reached=True)
    >>> monitor.values
    [1.0, 1.0, 1.0]

    Every formula a task file can hold is monitored (`load_task` refuses the one shape
    that cannot be, `check_monitorable`).
    """

    def __init__(self, task: Task, *, dt: float | None = None) -> None:
        self.specs = task.specs
        self.dt = dt
        self._formulas = [spec.parsed for spec in task.specs]  # parsed once, not per episode
        self._monitors: list[PrefixMonitor] | None = None
        self.values: list[float | None] = [None] * len(self.specs)

    def reset(self, params: Mapping[str, float] | None) -> None:
        """Start a new episode with its map's constants (`info["params"]` at reset)."""
        self._monitors = [
            PrefixMonitor(formula, params=params, dt=self.dt) for formula in self._formulas
        ]
        self.values = [None] * len(self.specs)

    def update(self, signals: Mapping[str, float]) -> Verdict:
        """Add one sample (`info["signals"]` of a reset or a step); return the verdict so far."""
        if self._monitors is None:
            raise PegError("the task monitor has no episode: reset(params) it at the env's reset")
        self.values = [monitor.update(signals) for monitor in self._monitors]
        return self.verdict

    @property
    def verdict(self) -> Verdict:
        hard = [v for spec, v in zip(self.specs, self.values, strict=True) if spec.hard]
        soft = [v for spec, v in zip(self.specs, self.values, strict=True) if not spec.hard]
        return Verdict(
            hard_violated=any(v is not None and v < 0 for v in hard),
            goal_reached=bool(soft) and all(v is not None and v >= 0 for v in soft),
        )
