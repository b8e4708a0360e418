"""Batched verdicts agree with one TaskMonitor per episode, the running fold and the fallback."""

import dataclasses

import numpy as np
import pytest

from peg_studio.learn.batch_monitor import BatchTaskMonitor
from peg_studio.task_monitor import TaskMonitor
from peg_studio.tasks import Spec, load_task


@pytest.mark.parametrize("extra", [None, "G(d_obs > 2 -> F[0, 3] v > 1)"])
def test_verdicts_match_task_monitors(extra):
    task = load_task("car-2d-paper")
    if extra is not None:  # a nested spec: followed by a PrefixMonitor per episode
        specs = (*task.specs, Spec(name="nested", formula=extra, hard=True))
        task = dataclasses.replace(task, specs=specs)
    n, params = 6, {"width": 30.0, "height": 25.0}
    batch = BatchTaskMonitor(task, n, params)
    singles = [TaskMonitor(task) for _ in range(n)]
    rng = np.random.default_rng(0)
    batch.reset(list(range(n)))
    for monitor in singles:
        monitor.reset(params)
    for step in range(80):
        signals = {
            "d_obs": rng.uniform(2.5, 12.0, n),
            "d_goal": rng.uniform(0.5, 30.0, n),
            "x": rng.uniform(-1.0, 31.0, n),
            "y": rng.uniform(1.0, 24.0, n),
            "v": rng.uniform(0.0, 2.0, n),
        }
        violated, reached = batch.update(signals)
        for i, monitor in enumerate(singles):
            verdict = monitor.update({name: float(values[i]) for name, values in signals.items()})
            assert (violated[i], reached[i]) == tuple(verdict), (step, i)
            np.testing.assert_allclose(batch.values[:, i], monitor.values)
        if step % 7 == 3:  # restart some episodes, as finished envs are
            rows = [step % n, (step + 2) % n]
            batch.reset(rows)
            for row in rows:
                singles[row].reset(params)
