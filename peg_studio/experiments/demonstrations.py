"""Synthetic demonstrations recorded through the product's own recorder, for the experiments."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from peg_studio.tasks import Task

__all__ = ["record_synthetic"]


def record_synthetic(
    task: Task, env: Any, demonstrators: Sequence[str], *, seed: int, out_dir: str | Path
) -> list[Any]:
    """Record one episode per demonstrator name with `SessionRecorder` and read them back.

    Episode i uses seed `seed + i` for both the env and the demonstrator, so a
    run is reproducible and every demonstration differs.
    """
    from peg_studio.session import SessionRecorder, read_session
    from peg_studio.worlds import world_of

    sessions = []
    for index, name in enumerate(demonstrators):
        demonstrator = world_of(task).make_demonstrator(name, env, seed + index)
        recorder = SessionRecorder.create(
            out_dir,
            task=task,
            env=env,
            seed=seed + index,
            operator=demonstrator.label,
            input_device=f"bot:{name}",
        )
        observation, info = recorder.last_observation, recorder.last_info
        demonstrator.reset(observation, info)
        terminated = truncated = False
        while not (terminated or truncated):
            intent = demonstrator.act(observation, info)
            observation, _, terminated, truncated, info = recorder.step(
                demonstrator.to_action(intent), raw=demonstrator.raw(intent)
            )
        recorder.close()
        sessions.append(read_session(recorder.path))
    return sessions
