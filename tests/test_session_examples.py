"""The bundled example sessions: good and bad takes per task, all re-scored without errors."""

from __future__ import annotations

from collections import defaultdict

import numpy as np
from session_helpers import resimulate

from peg_studio.learn.scoring import score_paths
from peg_studio.paths import EXAMPLES_DIR
from peg_studio.session import iter_session_paths, read_session
from peg_studio.tasks import list_tasks
from peg_studio.worlds import world_of


def test_every_task_has_labelled_good_and_bad_examples():
    by_task = defaultdict(list)
    for path in iter_session_paths([EXAMPLES_DIR]):
        session = read_session(path, use_cache=False)
        assert session.operator.startswith("synthetic:") and not session.truncated
        by_task[session.task_name].append(session)
    for task in list_tasks():
        best = f"synthetic:{world_of(task).demonstrators[0]}"
        # the best driver reaches the goal, or drives to the time limit where there is none
        assert any(
            s.operator == best and not s.incomplete and s.outcome in ("goal_reached", "stopped")
            for s in by_task[task.name]
        ), task.name
        assert any(s.outcome == "hard_violation" for s in by_task[task.name]), task.name


def test_every_example_resimulates_to_its_recorded_signals():
    for path in iter_session_paths([EXAMPLES_DIR]):
        session = read_session(path, use_cache=False)
        replayed = resimulate(session)
        for name, recorded in session.signals.items():
            assert np.allclose(replayed[name], recorded, atol=1e-6), (path.name, name)


def test_the_examples_rescore_and_agree_with_their_outcomes():
    result = score_paths([EXAMPLES_DIR])
    assert not result.errors and len(result.sessions) >= 2 * len(list_tasks())
    hard = {task.name: [s.name for s in task.specs if s.hard] for task in list_tasks()}
    for line in result.sessions:
        session = read_session(line.path)
        violated = any(not line.specs[name][2] for name in hard[line.task])
        assert violated == (session.outcome == "hard_violation"), line.path
        if session.outcome == "hard_violation":
            assert line.rank > 1
    for task in list_tasks():
        lines = [line for line in result.sessions if line.task == task.name]
        best = read_session(min(lines, key=lambda line: line.rank).path)
        assert best.outcome in ("goal_reached", "stopped") and not best.incomplete, task.name
