"""The studio's training jobs: module-level functions a worker process can run.

Each takes file paths and names (picklable) and calls the one training
pipeline (`peg_studio.worlds.training`), the same `peg-studio train` calls,
reporting through `progress` and returning plain data. Policies are written
under `<sessions>/<task>/policies/<reward source>/`, where Replay finds them.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from peg_studio.learn.curve import LearningCurve
from peg_studio.worlds import world_of

if TYPE_CHECKING:
    from peg_studio.tasks import Task

CURVE_POINTS = 200


def policy_folder(sessions_dir: Path, task_name: str, source: str) -> Path:
    return Path(sessions_dir) / task_name / "policies" / source


def reward_preview(task: Task, paths: Sequence[str | Path], source: str) -> Any:
    """The rewards training on these sessions with `source` will use (the world's recipe)."""
    from peg_studio.worlds.training import read_training_sessions

    sessions = read_training_sessions(paths).sessions
    recipe = world_of(task).recipe
    recipe.check_sessions(task, sessions)
    return recipe.reward_preview(task, sessions, source)


def train_job(
    task_name: str,
    paths: Sequence[str],
    source: str,
    seed: int,
    budget: int | None,
    out_dir: str,
    *,
    progress: Any = None,
) -> dict:
    """Train, evaluate and save a policy of `task_name` on the sessions at `paths`."""
    from peg_studio.tasks import load_task
    from peg_studio.worlds.training import TrainRequest, read_training_sessions, train_policy

    task = load_task(task_name)
    found = read_training_sessions(paths)
    trained = train_policy(
        task,
        found.sessions,
        TrainRequest(source=source, seed=seed, budget=budget),
        out_dir,
        progress=progress,
        curve=lambda episodes: live_curve(progress, episodes),
    )
    left_out = [*found.errors, *found.skipped]
    warnings = [trained.warning] if trained.warning else []
    if left_out:
        warnings.append(f"left out {len(left_out)} files: {'; '.join(left_out)}")
    return {
        "policy": str(trained.path),
        "evaluation": trained.evaluation,
        "warning": "; ".join(warnings) or None,
    }


def live_curve(progress: Any, episodes: int) -> LearningCurve | None:
    """The learner's `on_episode` sink that sends block means down the job's curve channel."""
    if progress is None or not hasattr(progress, "point"):
        return None
    return LearningCurve.with_points(progress.point, episodes, CURVE_POINTS)


def find_policy(sessions_dir: Path, task: Task, source: str | None = None) -> Path | None:
    """The trained policy of `task` for `source`, else the newest one of any source."""
    world = world_of(task)
    folders = [source] if source else list(world.reward_sources)
    found = [
        path
        for name in folders
        for path in policy_folder(sessions_dir, task.name, name).glob(world.policy_glob)
    ]
    if not found and source:
        return find_policy(sessions_dir, task, None)
    return max(found, key=lambda path: path.stat().st_mtime) if found else None


def policy_rollouts(
    task_name: str, policy_path: str, episodes: int, seed: int, *, progress: Any = None
) -> dict:
    """Test episodes of a saved policy with each step's drawing (run in a worker)."""
    from peg_studio.tasks import load_task

    task = load_task(task_name)
    rollouts = world_of(task).recipe.rollouts(
        task, policy_path, episodes=episodes, seed=seed, frames=True, progress=progress
    )
    return {
        "frames": rollouts.frames,
        "success": list(rollouts.success),
        "violations": list(rollouts.violations),
        "bounds": rollouts.bounds,
        "y_up": rollouts.y_up,
        "step_seconds": rollouts.step_seconds,
    }
