"""The car's learning recipe: a reward model fitted to the scored drives, PPO, test episodes.

Rewards come from the PeGLearn-scored demonstrations (`fit_car_reward`: sampled
and regressed, from the learned graph or the task's manual DAG) or from the
hand-written expert reward; PPO trains on them (`train_car_policy`), and a
few deterministic test episodes evaluate the saved policy.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from peg_studio.errors import PegError
from peg_studio.learn.rl.policy_metadata import trained_task_hash
from peg_studio.progress import PhaseProgress, ProgressCallback
from peg_studio.sim.canvas import world_bounds
from peg_studio.worlds.car import DEFAULT_TIMESTEPS
from peg_studio.worlds.training import (
    CurveFactory,
    Rollouts,
    TrainedPolicy,
    TrainRequest,
    real_time_rollouts,
)

if TYPE_CHECKING:
    from peg_studio.tasks import Task

__all__ = ["CAR_TEST_EPISODES", "RECIPE", "CarRecipe"]

CAR_TEST_EPISODES = 10
"""Deterministic test episodes after training (episode i from seed + i)."""
REWARD_MAP_CELLS = (60, 50)
"""Columns and rows of the learned reward's map over the workspace."""


def _learners() -> Any:
    """The car's learners: torch and stable-baselines3 come with them, so they load on demand."""
    try:
        from peg_studio.learn import car_reward, car_reward_model
        from peg_studio.learn.rl import ppo
    except ImportError as error:
        raise PegError(f"car training is not available in this build: {error}") from None
    return car_reward, car_reward_model, ppo


class CarRecipe:
    """The car world's recipe, as `peg_studio.worlds.training` calls it."""

    options: tuple[str, ...] = ()

    def check_sessions(self, task: Task, sessions: Sequence[Any]) -> None:
        """Any drives of the task train together: the reward model is fitted on all of them."""

    def train(
        self,
        task: Task,
        sessions: Sequence[Any],
        request: TrainRequest,
        out_dir: Path,
        *,
        progress: ProgressCallback | None = None,
        curve: CurveFactory | None = None,
    ) -> TrainedPolicy:
        car_reward, _, ppo = _learners()
        timesteps = request.budget or DEFAULT_TIMESTEPS
        reward, model, edges = "expert", None, None
        if request.source != "expert":
            table = request.scores(sessions, task)
            edges = tuple(table.graph.edges)
            reward = "learned"
            model = car_reward.fit_car_reward(
                sessions,
                table.scores,
                task,
                seed=request.seed,
                progress=PhaseProgress(progress, 0.0, 0.15, "reward fit"),
                top_states=car_reward.goal_states(sessions),
            )
        # Episodes end at the cap or sooner: the cap gives the fewest the run can have.
        episodes = timesteps // ppo.CarTrainingConfig().max_episode_steps
        on_episode = curve(episodes) if curve is not None else None
        path = ppo.train_car_policy(
            task,
            reward,
            reward_model=model,
            seed=request.seed,
            total_timesteps=timesteps,
            out_dir=out_dir,
            progress=PhaseProgress(progress, 0.15, 0.95, "PPO"),
            provenance={
                "reward_source": request.graph_name,
                "sessions": [str(Path(s.path).resolve()) for s in sessions],
            },
            on_episode=on_episode,
            starts=ppo.demonstration_starts(sessions),
        )
        if on_episode is not None and hasattr(on_episode, "flush"):
            on_episode.flush()
        tests = self.rollouts(
            task,
            path,
            episodes=CAR_TEST_EPISODES,
            seed=request.seed,
            frames=True,
            progress=PhaseProgress(progress, 0.95, 1.0, "test episodes"),
        )
        written = [path.name, path.with_suffix(".json").name]
        if model is not None:
            written.append("car_reward.pt")
        return TrainedPolicy(
            path=path,
            written=tuple(written),
            evaluation=tests.summary(),
            graph_edges=edges,
            rollouts=tests,
        )

    def trained_task_hash(self, policy_path: str | Path) -> str | None:
        """The task file hash a saved policy was trained on (None if it records none)."""
        return trained_task_hash(policy_path)

    def rollouts(
        self,
        task: Task,
        policy_path: str | Path,
        *,
        episodes: int,
        seed: int,
        frames: bool = False,
        progress: ProgressCallback | None = None,
        trust: bool = False,
    ) -> Rollouts:
        """Deterministic episodes of a saved car policy; episode i from seed + i. `trust`
        allows an SB3 zip, which runs code when loaded (`rollout_policy`)."""
        *_, ppo = _learners()
        report = ppo.rollout_policy(
            policy_path,
            task,
            episodes=episodes,
            seed=seed,
            frames=frames,
            progress=progress,
            trust=trust,
        )
        return real_time_rollouts(
            task,
            success=report.success,
            violations=report.violations,
            steps=report.steps,
            returns=report.returns,
            frames=report.frames if frames else None,
        )

    def reward_preview(self, task: Task, sessions: Sequence[Any], request: TrainRequest) -> None:
        """Nothing before training: the car's reward is fitted as training's first phase."""
        return None

    def trained_reward_map(self, task: Task, policy_path: Path) -> np.ndarray | None:
        """The learned reward over the workspace (rows from the far side, y up), when the
        reward model is a function of x and y only; None otherwise or for the expert reward."""
        _, car_reward_model, _ = _learners()
        model_path = Path(policy_path).parent / "car_reward.pt"
        if not model_path.is_file():
            return None
        model = car_reward_model.CarRewardModel.load(model_path)
        if set(model.features) != {"x", "y"}:
            return None
        env = task.make_env()
        xmin, ymin, xmax, ymax = world_bounds(env)
        env.close()
        xs = np.linspace(xmin, xmax, REWARD_MAP_CELLS[0])
        ys = np.linspace(ymax, ymin, REWARD_MAP_CELLS[1])
        points = {"x": np.tile(xs, len(ys)), "y": np.repeat(ys, len(xs))}
        features = np.column_stack([points[name] for name in model.features])
        rewards: np.ndarray = model.predict(features).reshape(len(ys), len(xs))
        return rewards


RECIPE = CarRecipe()
