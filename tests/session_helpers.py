"""Shared helpers of the session tests: a quick grid recording, a deep session comparison and
a re-simulation."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from peg_studio.paths import TASKS_DIR
from peg_studio.session import Session, SessionRecorder
from peg_studio.session.model import thaw
from peg_studio.tasks import Task, load_task
from peg_studio.worlds import world_of

STILL_GRID_TO_GOAL = [(0, 1), (0, 2), (0, 3), (0, 4), (1, 4), (2, 4), (3, 4), (4, 4)]
"""From the start of `still_grid_task` (map SFFFF / FFFFF / FFHFF / HFFHF / FFFFG) to the goal."""
STILL_GRID_INTO_HOLE = [(1, 0), (2, 0), (3, 0)]


def still_grid_task(folder: Path) -> Task:
    """grid-5x5 without slip, so that every move goes where it is meant to."""
    text = (TASKS_DIR / "grid-5x5.toml").read_text(encoding="utf-8")
    path = folder / "grid-still.toml"
    path.write_text(text.replace("slip = 0.2", "slip = 0.0"), encoding="utf-8")
    return load_task(path)


def record_grid_session(
    out_dir: Path,
    *,
    seed: int = 0,
    bot: str = "good",
    outcome: str | None = "stopped",
    stop_after: int | None = None,
) -> Session:
    """Record one real grid-5x5 episode driven by a synthetic demonstrator (stopped after
    `stop_after` steps, before the episode ends, when given)."""
    task = load_task("grid-5x5")
    env = task.make_env()
    recorder = SessionRecorder.create(
        out_dir,
        task=task,
        env=env,
        seed=seed,
        operator=f"synthetic:{bot}",
        input_device=f"bot:{bot}",
    )
    demonstrator = world_of(task).make_demonstrator(bot, env, seed)
    demonstrator.reset(recorder.last_observation, recorder.last_info)
    while not recorder.episode_over and recorder.steps != stop_after:
        intent = demonstrator.act(recorder.last_observation, recorder.last_info)
        recorder.step(demonstrator.to_action(intent), raw=demonstrator.raw(intent))
    return recorder.close(outcome)


def assert_same_session(a: Session, b: Session) -> None:
    """Every field equal (arrays exactly, NaN equal to NaN)."""
    assert thaw(a.header) == thaw(b.header)
    assert a.format_version == b.format_version
    for name in ("observations", "actions", "rewards", "sim_time", "host_time"):
        left, right = getattr(a, name), getattr(b, name)
        assert left.dtype == right.dtype and left.shape == right.shape, name
        assert np.array_equal(left, right, equal_nan=True), name
    assert list(a.signals) == list(b.signals)
    for name in a.signals:
        assert np.array_equal(a.signals[name], b.signals[name], equal_nan=True), name
    assert thaw(a.raw) == thaw(b.raw)
    assert a.pauses == b.pauses
    assert (a.outcome, a.truncated, a.duration_s, a.episode_over) == (
        b.outcome,
        b.truncated,
        b.duration_s,
        b.episode_over,
    )


def resimulate(session: Session) -> dict[str, np.ndarray]:
    """A session's signals re-simulated as Review does: today's task with the recorded env
    config, the recorded seed (which seeds the env's noise) and the recorded actions."""
    env = load_task(session.header["task"]["name"]).make_env(**session.header["env"]["config"])
    env.reset(seed=session.seed)
    space = env.action_space
    samples = [{name: session.signals[name][0] for name in session.signals}]
    for action in session.actions:
        value = int(action) if space.shape == () else np.asarray(action, dtype=space.dtype)
        samples.append(env.step(value)[-1]["signals"])
    env.close()
    return {name: np.array([sample[name] for sample in samples]) for name in session.signals}
