"""The studio's training jobs: module-level functions a worker process can run.

Each takes file paths and names (picklable), composes the learn layer's
public functions, reports through `progress` (mapped onto one bar across its
phases) and returns plain data. Policies are written under
`<sessions>/<task>/policies/<reward source>/`, where Replay finds them.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from peg_studio.errors import PegError
from peg_studio.learn.curve import LearningCurve

if TYPE_CHECKING:
    from peg_studio.tasks import Task

CURVE_POINTS = 200
GRID_TRIALS = 100
CAR_TEST_EPISODES = 10


class PhaseProgress:
    """Maps one phase's `progress(done, total)` onto [start, end] of the whole job (per mille)."""

    def __init__(self, progress: Any, start: float, end: float, label: str) -> None:
        self.progress, self.start, self.end, self.label = progress, start, end, label

    def __call__(self, done: int, total: int, message: str = "") -> bool:
        fraction = self.start + (self.end - self.start) * (done / total if total else 1.0)
        if self.progress is None:
            return True
        return self.progress(
            round(1000 * fraction), 1000, f"{self.label}: {message}" if message else self.label
        )


def policy_folder(sessions_dir: Path, task_name: str, source: str) -> Path:
    return Path(sessions_dir) / task_name / "policies" / source


def read_usable_sessions(paths: Sequence[str | Path]) -> list[Any]:
    """The sessions behind `paths` that are demonstrations (not discarded, with steps)."""
    from peg_studio.session import read_session

    sessions = [read_session(path) for path in paths]
    usable = [s for s in sessions if s.outcome != "discarded" and s.steps > 0]
    if not usable:
        raise PegError("no usable demonstrations of this task: record some first (Home -> Record)")
    return usable


def grid_sessions_on_one_map(sessions: Sequence[Any]) -> list[Any]:
    """The sessions recorded on the most common map (training needs one map)."""
    maps: dict[tuple, list[Any]] = {}
    for session in sessions:
        maps.setdefault(tuple(session.header["map"]), []).append(session)
    return max(maps.values(), key=len)


def grid_reward_preview(
    task: Task, paths: Sequence[str | Path], source: str, *, progress: Any = None
) -> dict:
    """The LfD-STL ramp reward of every cell for `source` ("learned" or "manual").

    The same rewards `train_grid_job` trains on (grid_policy's defaults, e.g.
    its `GRID_AGGREGATE`), so the heatmap shows what training will use.
    """
    from peg_studio.learn.grid_policy import grid_env_for_sessions, grid_rewards

    sessions = grid_sessions_on_one_map(read_usable_sessions(paths))
    env = grid_env_for_sessions(task, sessions)
    grid = env.unwrapped
    rewards = grid_rewards(task, sessions, grid.n_states, graph=source).rewards
    marks = {grid.state_to_cell(grid.start_state): "S", grid.state_to_cell(grid.goal_state): "G"}
    marks.update({grid.state_to_cell(s): "X" for s in grid.obstacle_states})
    env.close()
    return {
        "rewards": np.asarray(rewards).reshape(grid.nrow, grid.ncol),
        "marks": marks,
        "demos": len(sessions),
    }


def train_grid_job(
    task_name: str,
    paths: Sequence[str],
    source: str,
    seed: int,
    out_dir: str,
    *,
    progress: Any = None,
) -> dict:
    """Double-Q on the ramp rewards of the sessions, then 100 greedy trials; saves the policy."""
    from peg_studio.learn.grid_policy import (
        grid_env_for_sessions,
        save_grid_policy,
        train_grid_policy,
    )
    from peg_studio.learn.rl.double_q import default_episodes
    from peg_studio.learn.rl.evaluation import evaluate_policy
    from peg_studio.tasks import load_task

    task = load_task(task_name)
    sessions = grid_sessions_on_one_map(read_usable_sessions(paths))
    env = grid_env_for_sessions(task, sessions)
    curve = live_curve(progress, default_episodes(env.unwrapped.n_states))
    training = train_grid_policy(
        task,
        sessions,
        env=env,
        graph=source,
        seed=seed,
        progress=PhaseProgress(progress, 0.0, 0.9, "Double-Q"),
        on_episode=curve,
    )
    if curve is not None:
        curve.flush()
    evaluation = evaluate_policy(
        env,
        training.policy.actions,
        trials=GRID_TRIALS,
        seed=seed,
        progress=PhaseProgress(progress, 0.9, 1.0, "evaluation"),
    )
    path = save_grid_policy(
        training,
        out_dir,
        task=task,
        env=env,
        sessions=sessions,
        graph=source,
        seed=seed,
        evaluation=evaluation.summary(),
    )
    env.close()
    episodes = len(training.policy.episode_returns)
    return {
        "policy": str(path),
        "evaluation": evaluation.summary(),
        "episodes": episodes,
        "warning": training.warning,
    }


def train_car_job(
    task_name: str,
    paths: Sequence[str],
    source: str,
    seed: int,
    timesteps: int,
    out_dir: str,
    *,
    progress: Any = None,
) -> dict:
    """Scores -> car reward model -> PPO -> test rollouts; writes the policy zip in `out_dir`."""
    from peg_studio.learn.car_reward import fit_car_reward
    from peg_studio.learn.rl.ppo import CarTrainingConfig, rollout_policy, train_car_policy
    from peg_studio.learn.scoring import graph_scores
    from peg_studio.tasks import load_task

    task = load_task(task_name)
    sessions = read_usable_sessions(paths)
    model = None
    reward = "expert" if source == "expert" else "learned"
    if reward == "learned":
        model = fit_car_reward(
            sessions,
            graph_scores(sessions, task, source).scores,
            task,
            seed=seed,
            progress=PhaseProgress(progress, 0.0, 0.15, "reward fit"),
        )
    # Episodes end at the cap or sooner: the cap gives the fewest the run can have.
    curve = live_curve(progress, timesteps // CarTrainingConfig().max_episode_steps)
    path = train_car_policy(
        task,
        reward,
        reward_model=model,
        seed=seed,
        total_timesteps=timesteps,
        out_dir=out_dir,
        progress=PhaseProgress(progress, 0.15, 0.95, "PPO"),
        provenance={"studio_source": source, "sessions": [str(s.path) for s in sessions]},
        on_episode=curve,
    )
    if curve is not None:
        curve.flush()
    rollouts = rollout_policy(
        path,
        task,
        episodes=CAR_TEST_EPISODES,
        seed=seed,
        progress=PhaseProgress(progress, 0.95, 1.0, "test episodes"),
    )
    return {"policy": str(path), "evaluation": rollouts.summary(), "episodes": CAR_TEST_EPISODES}


def live_curve(progress: Any, episodes: int) -> LearningCurve | None:
    """The learner's `on_episode` sink that sends block means down the job's curve channel."""
    if progress is None or not hasattr(progress, "point"):
        return None
    return LearningCurve.with_points(progress.point, episodes, CURVE_POINTS)


def find_policy(sessions_dir: Path, task: Task, source: str | None = None) -> Path | None:
    """The trained policy of `task` for `source`, else the newest one of any source."""
    folders = [source] if source else list(("learned", "manual", "expert"))
    pattern = "policy.npz" if task.kind == "grid" else "ppo_*.zip"
    found = [
        path
        for name in folders
        for path in policy_folder(sessions_dir, task.name, name).glob(pattern)
    ]
    if not found and source:
        return find_policy(sessions_dir, task, None)
    return max(found, key=lambda path: path.stat().st_mtime) if found else None


def grid_rollouts(
    task: Task, policy_path: str | Path, episodes: int, seed: int, *, progress: Any = None
) -> dict:
    """Greedy episodes of a saved grid policy, each step's drawing captured for the replay."""
    from peg_studio.learn.rl.double_q import QPolicy
    from peg_studio.learn.rl.evaluation import evaluate_policy
    from peg_studio.ui.canvas import capture

    policy = QPolicy.load(policy_path)
    trained_for = policy.metadata.get("task")
    if trained_for not in (None, task.name):
        raise PegError(f"{policy_path} was trained for task {trained_for!r}, not {task.name!r}")
    env = task.make_env(**policy.metadata.get("env_config", {}))
    frames: list[list[Any]] = []

    def keep(env_: Any, trial: int, step: int) -> None:
        if step == 0:
            frames.append([])
        frames[trial].append(capture(env_.unwrapped, None))

    evaluation = evaluate_policy(
        env, policy.actions, trials=episodes, seed=seed, frame_hook=keep, progress=progress
    )
    bounds = env.unwrapped.world_bounds
    env.close()
    return {
        "frames": frames,
        "success": list(evaluation.successes),
        "violations": list(evaluation.violations),
        "bounds": bounds,
        "y_up": False,
        "step_seconds": None,
    }


def car_rollouts(
    task_name: str, policy_path: str, episodes: int, seed: int, *, progress: Any = None
) -> dict:
    """Deterministic episodes of a saved car policy with their drawings (run in a worker)."""
    from peg_studio.learn.rl.ppo import rollout_policy
    from peg_studio.tasks import load_task

    task = load_task(task_name)
    report_ = rollout_policy(
        policy_path, task, episodes=episodes, seed=seed, frames=True, progress=progress
    )
    env = task.make_env()
    bounds, step_seconds = env.unwrapped.world_bounds, env.unwrapped.step_seconds
    env.close()
    return {
        "frames": [[tuple(canvas.calls) for canvas in episode] for episode in report_.frames],
        "success": [bool(x) for x in report_.success],
        "violations": [bool(x) for x in report_.violations],
        "bounds": bounds,
        "y_up": True,
        "step_seconds": step_seconds,
    }
