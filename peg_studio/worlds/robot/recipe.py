"""The mobile robot's learning recipe: a reward model fitted to the scored drives, PPO or TQC
on it (option `agent`), seeded test episodes.

Rewards come from the PeGLearn-scored demonstrations (`learning.fit_robot_reward`: the
car's fit on the distances to the goal and to the nearest obstacle, the goal rated as the
best demonstration; from the learned graph or the task's manual DAG) or from the
paper-style expert reward.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from peg_studio.errors import ConfigError, PegError
from peg_studio.learn.rl.policy_metadata import trained_task_hash
from peg_studio.progress import PhaseProgress, ProgressCallback
from peg_studio.worlds.robot import AGENT_TIMESTEPS
from peg_studio.worlds.training import (
    CurveFactory,
    Rollouts,
    TrainedPolicy,
    TrainRequest,
    real_time_rollouts,
)

if TYPE_CHECKING:
    from peg_studio.tasks import Task
    from peg_studio.worlds.robot.env import RobotEnv

__all__ = ["RECIPE", "ROBOT_TEST_EPISODES", "RobotRecipe"]

ROBOT_TEST_EPISODES = 10
"""Deterministic test episodes after training (episode i from seed + i)."""
AGENT_OPTION = "agent"


def _learning() -> Any:
    """The robot's learners: torch, stable-baselines3 and sb3-contrib come with them."""
    try:
        from peg_studio.worlds.robot import learning
    except ImportError as error:
        raise PegError(f"robot training is not available in this build: {error}") from None
    return learning


class RobotRecipe:
    """The robot world's recipe, as `peg_studio.worlds.training` calls it."""

    options: tuple[str, ...] = (AGENT_OPTION,)
    """`agent`: "ppo" (the default) or "tqc"."""

    def check_sessions(self, task: Task, sessions: Sequence[Any]) -> None:
        """Any drives of the task train together: the reward's features hold on every layout."""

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
        learning = _learning()
        agent = str(request.options.get(AGENT_OPTION, learning.AGENTS[0]))
        if agent not in learning.AGENTS:
            raise ConfigError(
                f"unknown robot agent {agent!r}; valid agents: {', '.join(learning.AGENTS)}"
            )
        timesteps = request.budget or AGENT_TIMESTEPS[agent]
        reward, model, edges = "expert", None, None
        if request.source != "expert":
            table = request.scores(sessions, task)
            edges = tuple(table.graph.edges)
            reward = "learned"
            model = learning.fit_robot_reward(
                sessions,
                table.scores,
                task,
                seed=request.seed,
                progress=PhaseProgress(progress, 0.0, 0.1, "reward fit"),
            )
        env = task.make_env()
        cap = int(cast("RobotEnv", env.unwrapped).max_steps)
        env.close()
        # Episodes end at the cap or sooner: the cap gives the fewest the run can have.
        on_episode = curve(max(timesteps // cap, 1)) if curve is not None else None
        path = learning.train_robot_policy(
            task,
            agent,
            reward,
            reward_model=model,
            seed=request.seed,
            total_timesteps=timesteps,
            out_dir=out_dir,
            progress=PhaseProgress(progress, 0.1, 0.95, agent.upper()),
            provenance={
                "reward_source": request.graph_name,
                "sessions": [str(Path(s.path).resolve()) for s in sessions],
            },
            on_episode=on_episode,
        )
        if on_episode is not None and hasattr(on_episode, "flush"):
            on_episode.flush()
        report = learning.rollout_robot_policy(
            path,
            task,
            episodes=ROBOT_TEST_EPISODES,
            seed=request.seed,
            progress=PhaseProgress(progress, 0.95, 1.0, "test episodes"),
        )
        written = [path.name, path.with_suffix(".json").name]
        if model is not None:
            written.append(learning.REWARD_FILE)
        return TrainedPolicy(
            path=path,
            written=tuple(written),
            evaluation=report.summary(),
            graph_edges=edges,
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
        """Deterministic episodes of a saved robot policy; episode i from seed + i (a robot
        policy is always weights and JSON, so `trust` changes nothing)."""
        learning = _learning()
        report = learning.rollout_robot_policy(
            policy_path, task, episodes=episodes, seed=seed, frames=frames, progress=progress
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
        """Nothing before training: the reward is fitted as training's first phase."""
        return None

    def trained_reward_map(self, task: Task, policy_path: Path) -> np.ndarray | None:
        """None: the learned reward is a function of distances, not of a place on a map."""
        return None


RECIPE = RobotRecipe()
