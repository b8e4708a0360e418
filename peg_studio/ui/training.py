"""The studio's training jobs: module-level functions a worker process can run.

Each takes file paths, names and a `TrainRequest` (picklable) and calls the one
training pipeline (`peg_studio.worlds.training`), the same `peg-studio train`
calls, reporting through `progress` and returning plain data. Every run gets a
folder of its own, `<sessions>/<task>/runs/<UTC time>/`, with the policy and
`run.json` (its configuration and result); Replay lists them, newest first.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from peg_studio.errors import PegError
from peg_studio.learn.curve import LearningCurve
from peg_studio.progress import report
from peg_studio.worlds import world_of

if TYPE_CHECKING:
    from peg_studio.tasks import Task
    from peg_studio.worlds.training import TrainRequest

CURVE_POINTS = 200


def runs_folder(sessions_dir: Path, task_name: str) -> Path:
    return Path(sessions_dir) / task_name / "runs"


def new_run_folder(sessions_dir: Path, task_name: str, now: datetime | None = None) -> Path:
    """A new, empty folder for one training run, named by its UTC start time (sortable)."""
    stamp = (now or datetime.now(UTC)).strftime("%Y%m%dT%H%M%SZ")
    parent = runs_folder(sessions_dir, task_name)
    parent.mkdir(parents=True, exist_ok=True)
    for counter in range(1, 1000):
        folder = parent / (stamp if counter == 1 else f"{stamp}-{counter}")
        try:
            folder.mkdir()
        except FileExistsError:
            continue
        return folder
    raise PegError(f"too many training runs started at {stamp} in {parent}")


@dataclass(frozen=True)
class TrainingRun:
    """A finished run as Replay lists it: its folder, policy file and `run.json`."""

    folder: Path
    policy: Path
    record: dict

    @property
    def name(self) -> str:
        """The run folder's name; `policies/<source>` for a policy kept the earlier way."""
        if self.folder.parent.name == LEGACY_POLICIES:
            return f"{LEGACY_POLICIES}/{self.folder.name}"
        return self.folder.name

    @property
    def label(self) -> str:
        """One line: when, the reward source, the seed and how the policy did."""
        configuration = self.record.get("configuration", {})
        evaluation = self.record.get("result", {}).get("evaluation", {})
        success = evaluation.get("success_rate")
        return (
            f"{self.name} · {configuration.get('source', '?')} · seed "
            f"{configuration.get('seed', '?')}"
            + (f" · success {success:.0%}" if isinstance(success, int | float) else "")
        )


LEGACY_POLICIES = "policies"
"""Where policies were kept before each run had its own folder: `<task>/policies/<source>/`."""


def list_runs(sessions_dir: Path, task: Task) -> list[TrainingRun]:
    """The task's finished runs (a policy file and `run.json`), newest first, then the
    policies trained before runs had folders of their own (one per reward source), so that
    none of them is lost from Replay."""
    from peg_studio.worlds.training import RUN_RECORD

    world = world_of(task)
    runs = []
    for folder in sorted(runs_folder(sessions_dir, task.name).glob("*"), reverse=True):
        policies = sorted(folder.glob(world.policy_glob))
        record_path = folder / RUN_RECORD
        if not policies or not record_path.is_file():
            continue  # cancelled or still training
        try:
            record = json.loads(record_path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        runs.append(TrainingRun(folder, policies[-1], record))
    legacy = Path(sessions_dir) / task.name / LEGACY_POLICIES
    for folder in sorted(legacy.glob("*")):
        policies = sorted(folder.glob(world.policy_glob))
        if policies:
            record = {"configuration": {"source": folder.name}}
            runs.append(TrainingRun(folder, policies[-1], record))
    return runs


def reward_preview(
    task: Task, paths: Sequence[str | Path], request: TrainRequest, include_incomplete: bool
) -> Any:
    """The rewards training on these sessions with `request` will use (the world's recipe)."""
    from peg_studio.worlds.training import read_training_sessions

    sessions = read_training_sessions(paths, include_incomplete=include_incomplete).sessions
    recipe = world_of(task).recipe
    recipe.check_sessions(task, sessions)
    return recipe.reward_preview(task, sessions, request)


def train_job(
    task_name: str,
    paths: Sequence[str],
    request: TrainRequest,
    out_dir: str,
    include_incomplete: bool = False,
    *,
    progress: Any = None,
) -> dict:
    """Train, evaluate and save a policy of `task_name` on the sessions at `paths`."""
    from peg_studio.tasks import load_task
    from peg_studio.worlds.training import read_training_sessions, train_policy

    task = load_task(task_name)
    found = read_training_sessions(paths, include_incomplete=include_incomplete)
    trained = train_policy(
        task,
        found.sessions,
        request,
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
        "replay": (request.seed, replay_episodes(trained.rollouts))
        if trained.rollouts is not None
        else None,
    }


def live_curve(progress: Any, episodes: int) -> LearningCurve | None:
    """The learner's `on_episode` sink that sends block means down the job's curve channel."""
    if progress is None or not hasattr(progress, "point"):
        return None
    return LearningCurve.with_points(progress.point, episodes, CURVE_POINTS)


def replay_episodes(rollouts: Any) -> list[dict]:
    """Replay's episodes (drawings, outcome, how to show them) from a recipe's `Rollouts`."""
    return [
        {
            "frames": frames,
            "success": success,
            "violation": violation,
            "bounds": rollouts.bounds,
            "y_up": rollouts.y_up,
            "step_seconds": rollouts.step_seconds,
        }
        for frames, success, violation in zip(
            rollouts.frames or [[] for _ in rollouts.success],
            rollouts.success,
            rollouts.violations,
            strict=True,
        )
    ]


def policy_rollouts(
    task_name: str, policy_path: str, episodes: int, seed: int, *, progress: Any = None
) -> dict:
    """Test episodes of a saved policy with each step's drawing (run in a worker).

    Episode i runs from seed + i, as in `peg-studio replay`; each is sent down the job's
    `partial` channel as soon as it is done, so Replay shows the first while the rest run."""
    from peg_studio.tasks import load_task

    task = load_task(task_name)
    recipe = world_of(task).recipe
    done: list[dict] = []
    report(progress, 0, episodes, "loading the policy")
    for episode in range(episodes):
        rollouts = recipe.rollouts(task, policy_path, episodes=1, seed=seed + episode, frames=True)
        done.extend(replay_episodes(rollouts))
        if hasattr(progress, "partial"):
            progress.partial(done[-1])
        report(progress, episode + 1, episodes, f"episode {episode + 1} of {episodes} done")
    return {"episodes": done}
