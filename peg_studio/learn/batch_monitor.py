"""`TaskMonitor`'s verdicts for many episodes at once, one array of samples per step.

Training steps many envs together; judging each with its own `TaskMonitor`
costs a Python pass through every spec's monitor per env and step, more than
the batched car dynamics themselves. The common specs, `G(p)` and `F(p)` with
an unbounded window around a formula `p` of the current sample only, have
as prefix robustness at t = 0 the running minimum (maximum) of p's
robustness, which one evaluation computes for every env at once (a
non-temporal formula's value at a sample depends on that sample only). Any
other spec is followed by a `PrefixMonitor` per env.
tests/learn/test_batch_monitor.py checks the verdicts
against `TaskMonitor`'s.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from peg_studio.stl import PrefixMonitor
from peg_studio.stl import ast as stl
from peg_studio.stl.offline import Evaluation, check_params, evaluate

if TYPE_CHECKING:
    from peg_studio.tasks import Task

__all__ = ["BatchTaskMonitor"]


class BatchTaskMonitor:
    """The hard-violation and goal verdicts of `n` episodes of `task` (see `TaskMonitor`).

    Every episode has the same map constants `params` (`info["params"]` at a reset).
    `reset(rows)` starts the listed episodes; `update(signals)` adds one sample per episode
    (`signals[name]` an array of n) and returns (hard_violated, goal_reached), two boolean
    arrays of n.
    """

    def __init__(
        self,
        task: Task,
        n: int,
        params: Mapping[str, float] | None = None,
        *,
        dt: float | None = None,
    ) -> None:
        self.specs = task.specs
        self.n = n
        self.params = params
        self.dt = dt
        self._checked_params = check_params(params)
        self.values = np.full((len(self.specs), n), np.nan)
        self._running: list[tuple[bool, stl.Formula] | None] = [
            _running_form(spec.parsed) for spec in self.specs
        ]
        self._monitors: list[list[PrefixMonitor | None]] = [[None] * n for _ in self.specs]
        self._hard = np.array([spec.hard for spec in self.specs], dtype=bool)

    def reset(self, rows: Sequence[int]) -> None:
        for row in rows:
            for j, spec in enumerate(self.specs):
                self.values[j, row] = np.nan
                if self._running[j] is None:
                    self._monitors[j][row] = PrefixMonitor(
                        spec.parsed, params=self.params, dt=self.dt
                    )

    def update(
        self, signals: Mapping[str, NDArray[np.float64]], rows: NDArray[np.int64] | None = None
    ) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
        """Add this step's sample of every episode, or of `rows` only (the others keep theirs);
        the verdicts of all n."""
        rows = np.arange(self.n) if rows is None else rows
        for j, form in enumerate(self._running):
            if form is None:
                for row in rows:
                    monitor = self._monitors[j][row]
                    if monitor is not None:
                        now = {name: float(values[row]) for name, values in signals.items()}
                        self.values[j, row] = monitor.update(now)
                continue
            keeps_minimum, operand = form
            batch = Evaluation(signals, self._checked_params, self.dt, (self.n,), None)
            with np.errstate(all="ignore"):  # 0/0 is reported by Evaluation.defined
                sample = batch.full(evaluate(operand, batch))[rows]
            before = self.values[j, rows]
            folded = np.minimum(before, sample) if keeps_minimum else np.maximum(before, sample)
            self.values[j, rows] = np.where(np.isnan(before), sample, folded)
        hard = self.values[self._hard]
        soft = self.values[~self._hard]
        violated: NDArray[np.bool_] = np.any(hard < 0, axis=0)
        reached: NDArray[np.bool_] = (
            np.all(soft >= 0, axis=0) if len(soft) else np.zeros(self.n, dtype=bool)
        )
        return violated, reached


def _running_form(formula: stl.Formula) -> tuple[bool, stl.Formula] | None:
    """(True, p) for G(p), (False, p) for F(p), p of the current sample and the window to the
    trace's end; None for any other formula."""
    if not isinstance(formula, stl.Always | stl.Eventually) or formula.interval is not None:
        return None
    if stl.is_temporal(formula.operand):
        return None
    return isinstance(formula, stl.Always), formula.operand
