"""One training pipeline, from session files to a saved, evaluated policy, for every world.

`peg-studio train` and the studio's Train scene both call `read_training_sessions`
and then `train_policy`, so the same sessions meet the same checks, the same
errors and give the same policy files. What differs between worlds (how
rewards are inferred, which learner, how a policy is evaluated and saved) is
the world's recipe, looked up in the registry.

A recipe (`peg_studio/worlds/<name>/recipe.py`, `RECIPE`) provides:

- `options`: the names of the world-specific settings `TrainRequest.options` may hold;
- `check_sessions(task, sessions)`: raise a PegError when these sessions cannot
  train one policy together (e.g. grid sessions recorded on different maps);
- `train(task, sessions, request, out_dir, *, progress, curve)` -> `TrainedPolicy`;
- `rollouts(task, policy_path, *, episodes, seed, frames, progress)` -> `Rollouts`;
- `reward_preview(task, sessions, request)`: the inferred rewards to show before
  training, when `World.previews_rewards`.
- `trained_reward_map(task, policy_path)`: the reward a saved policy was trained on
  as an image-like array, when the world can draw it after training (else None).
- `trained_task_hash(policy_path)`: the task file hash a saved policy records (None
  if it records none), which `retrain_warning` compares with today's.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from peg_studio.errors import PegError
from peg_studio.learn.curve import EpisodeCallback
from peg_studio.progress import ProgressCallback
from peg_studio.worlds import world_of

if TYPE_CHECKING:
    from peg_studio.tasks import Task

__all__ = [
    "GRAPH_AGGREGATES",
    "RUN_RECORD",
    "CurveFactory",
    "Rollouts",
    "TrainRequest",
    "TrainedPolicy",
    "TrainingSessions",
    "read_training_sessions",
    "retrain_warning",
    "train_policy",
    "write_run_record",
]

GRAPH_AGGREGATES = ("sum", "votes")
"""How PeGLearn may combine the demonstrations' local graphs (see `learn_graph`)."""
RUN_RECORD = "run.json"
"""The file in a training run's folder with its configuration and result."""

CurveFactory = Callable[[int], EpisodeCallback | None]
"""Given the number of training episodes to expect, the callback that receives each one's return."""


@dataclass(frozen=True)
class TrainRequest:
    """What to train: the reward source, the seed, the budget and world-specific options."""

    source: str = "learned"
    """"learned" (PeGLearn's graph), "manual" (the task's DAG) or "expert" (the world's own
    reward, where it has one)."""
    graph_file: Path | None = None
    """A saved performance graph (graph.json) to use as is instead of `source`'s."""
    seed: int = 0
    budget: int | None = None
    """In the world's `Budget.unit`; None: the world's default."""
    options: Mapping[str, Any] = field(default_factory=dict)
    """World-specific settings (the grid's `reward_mode` and `aggregate`)."""
    graph_aggregate: str = "sum"
    """How PeGLearn combines the demonstrations' local graphs ("sum" or "votes"), for the
    learned graph."""
    hard_above_soft: bool = False
    """Put every hard specification above every soft one in the learned graph."""

    @property
    def graph_name(self) -> str:
        """How the policy file names the rewards' graph: "learned", "manual" or the file."""
        return str(self.graph_file) if self.graph_file is not None else self.source

    def scores(self, sessions: Sequence[Any] | Any, task: Task) -> Any:
        """The sessions' `ScoreTable` under this request's graph: the one a recipe trains on.

        `sessions` may be their robustness matrix (see `graph_scores`)."""
        from peg_studio.learn.scoring import graph_scores

        return graph_scores(sessions, task, self.graph, **self.graph_learning)

    @property
    def graph(self) -> Any:
        """The graph to weigh the specs with: the loaded `graph_file`, else `source`."""
        from peg_studio.learn.graph import load_graph

        return load_graph(self.graph_file) if self.graph_file is not None else self.source

    @property
    def graph_learning(self) -> dict[str, Any]:
        """`graph_scores`' settings for learning the graph."""
        return {"aggregate": self.graph_aggregate, "hard_above_soft": self.hard_above_soft}

    def as_json(self) -> dict[str, Any]:
        """The request as a run's configuration records it."""
        return {
            "source": self.graph_name,
            "seed": self.seed,
            "budget": self.budget,
            "options": dict(self.options),
            "graph_aggregate": self.graph_aggregate,
            "hard_above_soft": self.hard_above_soft,
        }


@dataclass(frozen=True)
class TrainedPolicy:
    """A saved policy and what to tell the person who trained it."""

    path: Path
    """The policy file Replay and `peg-studio replay` take."""
    written: tuple[str, ...]
    """Names of every file written beside it."""
    evaluation: dict[str, float]
    """The evaluation summary (success_rate, violation_rate, mean_steps, mean_return)."""
    graph_edges: tuple[tuple[str, str], ...] | None = None
    """The performance graph the rewards came from; None for the expert reward."""
    warning: str | None = None
    """Why the policy cannot be good, when the rewards already say so."""
    rollouts: Rollouts | None = None
    """The test episodes behind `evaluation` with their drawings, when the recipe kept them:
    Replay shows them at once instead of running them again in a new process."""


@dataclass(frozen=True)
class Rollouts:
    """Test episodes of a saved policy; `frames[i][t]` is the drawing of episode i at step t."""

    success: tuple[bool, ...]
    violations: tuple[bool, ...]
    steps: tuple[int, ...]
    returns: tuple[float, ...]
    frames: list[list[tuple[Any, ...]]] | None
    bounds: tuple[float, float, float, float]
    y_up: bool
    step_seconds: float | None
    """Sim seconds per step (real-time worlds); None for a turn-based world."""

    def summary(self) -> dict[str, float]:
        count = len(self.success)
        return {
            "success_rate": sum(self.success) / count,
            "violation_rate": sum(self.violations) / count,
            "mean_steps": sum(self.steps) / count,
            "mean_return": sum(self.returns) / count,
        }


def real_time_rollouts(
    task: Task,
    *,
    success: Sequence[Any],
    violations: Sequence[Any],
    steps: Sequence[Any],
    returns: Sequence[Any],
    frames: Sequence[Sequence[Any]] | None,
) -> Rollouts:
    """Test episodes of a real-time world, drawn as its env draws: the bounds, the y axis
    and the step length are read from a fresh env of `task`; `frames` are canvases or
    their calls."""
    from peg_studio.sim.canvas import world_bounds

    env = task.make_env()
    try:
        unwrapped: Any = env.unwrapped  # a real-time world env: world_y_up, step_seconds
        bounds = world_bounds(env)
        y_up = bool(unwrapped.world_y_up)
        step_seconds = float(unwrapped.step_seconds)
    finally:
        env.close()
    return Rollouts(
        success=tuple(bool(x) for x in success),
        violations=tuple(bool(x) for x in violations),
        steps=tuple(int(x) for x in steps),
        returns=tuple(float(x) for x in returns),
        frames=None
        if frames is None
        else [[tuple(getattr(c, "calls", c)) for c in episode] for episode in frames],
        bounds=bounds,
        y_up=y_up,
        step_seconds=step_seconds,
    )


@dataclass(frozen=True)
class TrainingSessions:
    """The demonstrations to train on, and one line per file that was left out and why."""

    sessions: list[Any]
    errors: list[str]
    """Files that could not be read: the input was bad."""
    skipped: list[str]
    """Readable files left out: discarded takes, takes without a step and, unless included,
    incomplete takes (stopped before their episode ended)."""


def read_training_sessions(
    paths: Sequence[str | Path], *, include_incomplete: bool = False
) -> TrainingSessions:
    """Read session files and folders; PegError when none of them is a usable demonstration."""
    from peg_studio.session import iter_session_paths, read_session

    sessions, errors, skipped = [], [], []
    for path in iter_session_paths(paths):
        try:
            session = read_session(path)
        except PegError as error:
            errors.append(str(error))
            continue
        reason = session.left_out_because(include_incomplete=include_incomplete)
        if reason is not None:
            skipped.append(f"{path}: {reason}")
        elif session.steps == 0:
            skipped.append(f"{path}: no steps")
        else:
            sessions.append(session)
    if not sessions:
        incomplete = any("incomplete" in line for line in skipped)
        raise PegError(
            "no usable demonstration to train on: record some "
            "(peg-studio record, or Home -> Record in the studio)"
            + ("; incomplete takes count with --include-incomplete" if incomplete else "")
        )
    return TrainingSessions(sessions, errors, skipped)


def train_policy(
    task: Task,
    sessions: Sequence[Any],
    request: TrainRequest,
    out_dir: str | Path,
    *,
    progress: ProgressCallback | None = None,
    curve: CurveFactory | None = None,
) -> TrainedPolicy:
    """Check the sessions against the task and its world, then train with the world's recipe.

    Raises PegError naming the problem and the fix: sessions of another task, a
    reward source the world has not, sessions that cannot train together.
    """
    others = sorted({s.task_name for s in sessions if s.task_name != task.name})
    if others:
        raise PegError(
            f"sessions of tasks {others} given for task {task.name!r}; train one task at a time"
        )
    world = world_of(task)
    if request.source not in world.reward_sources:
        raise PegError(
            f"the {world.name} world has no {request.source!r} reward; "
            f"choose one of {', '.join(world.reward_sources)}"
        )
    recipe = world.recipe
    unknown = sorted(set(request.options) - set(recipe.options))
    if unknown:
        flag = unknown[0].replace("_", "-")
        raise PegError(
            f"--{flag} does not apply to {world.name} tasks"
            + (f"; its options: {', '.join(recipe.options)}" if recipe.options else "")
        )
    if request.graph_aggregate not in GRAPH_AGGREGATES:
        raise PegError(
            f"unknown graph aggregate {request.graph_aggregate!r}; "
            f"choose one of {', '.join(GRAPH_AGGREGATES)}"
        )
    recipe.check_sessions(task, sessions)
    trained: TrainedPolicy = recipe.train(
        task, list(sessions), request, Path(out_dir), progress=progress, curve=curve
    )
    write_run_record(Path(out_dir), task, sessions, request, trained)
    return trained


def write_run_record(
    folder: Path, task: Task, sessions: Sequence[Any], request: TrainRequest, trained: TrainedPolicy
) -> Path:
    """`run.json` beside the policy: what was trained on, with which choices, and the result,
    so that a run folder says what it holds (Replay lists runs by it)."""
    record = {
        "task": task.name,
        "configuration": {
            **request.as_json(),
            "sessions": [str(Path(session.path).resolve()) for session in sessions],
        },
        "result": {
            "policy": trained.path.name,
            "evaluation": trained.evaluation,
            "graph_edges": [list(edge) for edge in trained.graph_edges or ()],
            "warning": trained.warning,
        },
    }
    path = folder / RUN_RECORD
    path.write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    return path


def retrain_warning(task: Task, policy_path: str | Path) -> str | None:
    """The one line replay shows when `task`'s file changed since the policy was trained on it.

    The policy answers the task it was trained on: a car policy trained before the steering
    sign was fixed steers mirrored, one trained before a spec or a parameter changed still
    follows the old one. None when the file is the one the policy records, and when the
    policy's files cannot be read (running it reports that).
    """
    try:
        if world_of(task).recipe.trained_task_hash(policy_path) == task.file_hash:
            return None
    except PegError:
        return None
    return (
        f"task {task.name} changed since this policy was trained on it; "
        "retrain it (it still follows the old task)"
    )
