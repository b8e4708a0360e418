"""The live task monitor: each value is the offline robustness of the prefix, step by step."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from peg_studio import stl
from peg_studio.errors import PegError
from peg_studio.paths import EXAMPLES_DIR
from peg_studio.session import read_session
from peg_studio.task_monitor import TaskMonitor, Verdict
from peg_studio.tasks import Spec, load_task

EXAMPLES = sorted(EXAMPLES_DIR.glob("*.pegs"))


def _specs(*specs: Spec) -> SimpleNamespace:
    return SimpleNamespace(specs=specs)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda path: path.stem)
def test_every_value_is_the_robustness_of_the_prefix_recorded_so_far(path):
    session = read_session(path)
    task = load_task(session.task_name)
    monitor = TaskMonitor(task, dt=session.dt)
    monitor.reset(session.params)
    names = list(session.signals)
    for index in range(session.steps + 1):
        verdict = monitor.update({name: session.signals[name][index] for name in names})
        prefix = {name: session.signals[name][: index + 1] for name in names}
        offline = [
            float(stl.robustness(spec.parsed, prefix, params=session.params, dt=session.dt)[0])
            for spec in task.specs
        ]
        assert monitor.values == pytest.approx(offline), index
        hard = [value for spec, value in zip(task.specs, offline, strict=True) if spec.hard]
        soft = [value for spec, value in zip(task.specs, offline, strict=True) if not spec.hard]
        assert verdict == (min(hard) < 0, min(soft) >= 0)
    ended_in_violation = session.outcome == "hard_violation"
    assert monitor.verdict.hard_violated == ended_in_violation


def test_the_verdicts_hard_violation_and_goal():
    monitor = TaskMonitor(
        _specs(
            Spec("safe", "G(d >= 1)", hard=True),
            Spec("there", "F(g < 1)"),
            Spec("soon", "F[0, 2](g < 1)"),
        )
    )
    monitor.reset({})
    assert monitor.values == [None, None, None] and monitor.verdict == (False, False)
    assert monitor.update({"d": 3.0, "g": 4.0}) == Verdict(False, False)
    assert monitor.update({"d": 2.0, "g": 0.5}) == Verdict(False, True)  # every soft spec holds
    assert monitor.update({"d": 0.5, "g": 0.0}) == Verdict(True, True)  # and now a hard one fails
    assert monitor.values == [-0.5, 1.0, 1.0]
    monitor.reset({})  # a new episode forgets the old one
    assert monitor.values == [None, None, None]
    assert monitor.update({"d": 3.0, "g": 4.0}) == Verdict(False, False)


def test_a_task_without_soft_specs_never_reaches_a_goal():
    monitor = TaskMonitor(_specs(Spec("safe", "G(d >= 1)", hard=True)))
    monitor.reset(None)
    assert monitor.update({"d": 2.0}) == Verdict(hard_violated=False, goal_reached=False)


def test_time_bounds_are_in_seconds_with_the_step_period():
    spec = _specs(Spec("soon", "F[0, 0.2s](g < 1)"))
    monitor = TaskMonitor(spec, dt=0.1)  # 0.2 s: samples 0, 1 and 2
    monitor.reset(None)
    for g in (5.0, 5.0, 5.0, 0.0):
        monitor.update({"g": g})
    assert monitor.values == [-4.0]


def test_an_update_before_an_episode_is_refused_and_a_nested_open_spec_is_monitored():
    monitor = TaskMonitor(_specs(Spec("nested", "once(F(x > 0))")))
    with pytest.raises(PegError, match=r"no episode: reset\(params\)"):
        monitor.update({"x": 1.0})
    monitor.reset(None)
    assert [monitor.update({"x": x}).goal_reached for x in (-1.0, 2.0)] == [False, True]
    assert monitor.values == [2.0]
