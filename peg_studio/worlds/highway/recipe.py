"""The highway's learning recipe: a reward fitted to the scored drives, PPO, test episodes.

The learned reward is the car's recipe on the highway's signals: each
demonstration state carries its drive's PeGLearn score (as a ramp), spread by
Gaussian sampling and regressed by a small MLP over `REWARD_FEATURES` (the
specs' signals and the time; `peg_studio.learn.car_reward.fit_car_reward`);
PPO (stable-baselines3, the learners' `train_ppo`) maximizes it per step
(`LearnedHighwayReward`), or the hand-written `ExpertHighwayReward`. A test
episode succeeds when no spec is violated and the car drove at least
`MIN_DISTANCE_M`.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from peg_studio.errors import ConfigError, PegError
from peg_studio.learn.rl.policy_metadata import trained_task_hash
from peg_studio.progress import PhaseProgress, ProgressCallback, report
from peg_studio.sim.canvas import RecordingCanvas
from peg_studio.sim.config import config_from_mapping
from peg_studio.worlds.highway import DEFAULT_TIMESTEPS
from peg_studio.worlds.highway.env import HighwayConfig
from peg_studio.worlds.highway.rewards import (
    REWARD_FEATURES,
    ExpertHighwayReward,
    LearnedHighwayReward,
)
from peg_studio.worlds.training import (
    CurveFactory,
    Rollouts,
    TrainedPolicy,
    TrainRequest,
    real_time_rollouts,
)

if TYPE_CHECKING:
    from peg_studio.tasks import Task
    from peg_studio.worlds.highway.env import HighwayEnv

__all__ = [
    "HIGHWAY_TEST_EPISODES",
    "MIN_DISTANCE_M",
    "RECIPE",
    "HighwayEvaluation",
    "HighwayRecipe",
    "evaluate_policy",
]

HIGHWAY_TEST_EPISODES = 10
"""Seeded test episodes after training in the studio (episode i from seed + i)."""
MIN_DISTANCE_M = 450.0
"""A successful test episode drives at least this far (m): 15 m/s on average over 30 s."""
REWARD_MODEL = "highway_reward.pt"


def _learners() -> Any:
    """torch and stable-baselines3 come with the learners, so they load on demand."""
    try:
        from peg_studio.learn import car_reward, car_reward_model
        from peg_studio.learn.rl import ppo
    except ImportError as error:
        raise PegError(f"highway training is not available in this build: {error}") from None
    return car_reward, car_reward_model, ppo


def make_training_env(task: Task, reward: str, model: Any = None, seed: int | None = None) -> Any:
    """The task's env inside the reward wrapper PPO trains and is tested on."""
    env = task.make_env(seed=seed)
    if reward == "learned":
        if model is None:
            raise ConfigError("the learned highway reward needs its fitted reward model")
        return LearnedHighwayReward(env, model, task)
    if reward == "expert":
        return ExpertHighwayReward(env, task)
    raise ConfigError(f"unknown highway reward {reward!r}; valid rewards: learned, expert")


@dataclass(frozen=True)
class HighwayEvaluation:
    """Seeded test episodes of a highway policy."""

    success: tuple[bool, ...]
    """No spec violated and at least MIN_DISTANCE_M driven."""
    violations: tuple[bool, ...]
    """A hard spec violated."""
    steps: tuple[int, ...]
    returns: tuple[float, ...]
    distance_m: tuple[float, ...]
    mean_speed_m_s: tuple[float, ...]
    frames: list[list[tuple[Any, ...]]] | None = None

    def summary(self) -> dict[str, float]:
        count = len(self.success)
        return {
            "episodes": count,
            "success_rate": sum(self.success) / count,
            "violation_rate": sum(self.violations) / count,
            "mean_steps": sum(self.steps) / count,
            "mean_return": sum(self.returns) / count,
            "mean_speed_m_s": sum(self.mean_speed_m_s) / count,
            "mean_distance_m": sum(self.distance_m) / count,
        }


def evaluate_policy(
    policy: Any,
    task: Task,
    reward: str,
    model: Any,
    *,
    episodes: int,
    seed: int,
    frames: bool = False,
    progress: ProgressCallback | None = None,
) -> HighwayEvaluation:
    """Run `policy.predict(observation, deterministic=True)` for `episodes` episodes, episode
    i reset with `seed + i`, returns in the training reward."""
    if episodes < 1:
        raise ConfigError(f"episodes must be at least 1, got {episodes}")
    env = make_training_env(task, reward, model)
    base = cast("HighwayEnv", env.unwrapped)
    success, violations, steps, returns, distances, speeds = [], [], [], [], [], []
    episode_frames: list[list[tuple[Any, ...]]] = []
    for episode in range(episodes):
        observation, _ = env.reset(seed=seed + episode)
        start = base.distance_along(base.ego)
        canvases = [_drawing(base)] if frames else []
        total, count, speed_sum, violated, satisfied = 0.0, 0, 0.0, False, False
        while True:
            action, _ = policy.predict(observation, deterministic=True)
            observation, value, terminated, truncated, info = env.step(action)
            total += float(value)
            count += 1
            speed_sum += info["signals"]["v"]
            violated = violated or info["hard_violation"]
            if frames:
                canvases.append(_drawing(base))
            if terminated or truncated:
                satisfied = info["all_satisfied"] and info["event"] != "collision"
                break
        distance = base.distance_along(base.ego) - start
        success.append(satisfied and not violated and distance >= MIN_DISTANCE_M)
        violations.append(violated)
        steps.append(count)
        returns.append(total)
        distances.append(distance)
        speeds.append(speed_sum / count)
        if frames:
            episode_frames.append(canvases)
        report(progress, episode + 1, episodes, "test episodes")
    env.close()
    return HighwayEvaluation(
        tuple(success),
        tuple(violations),
        tuple(steps),
        tuple(returns),
        tuple(distances),
        tuple(speeds),
        episode_frames if frames else None,
    )


def _drawing(env: Any) -> tuple[Any, ...]:
    canvas = RecordingCanvas()
    env.draw(canvas)
    return tuple(canvas.calls)


def fit_reward(task: Task, sessions: Sequence[Any], scores: Any, seed: int, progress: Any) -> Any:
    """The learned reward model of the scored sessions (the car's fit on the highway signals)."""
    car_reward, _, _ = _learners()
    return car_reward.fit_car_reward(
        sessions,
        scores,
        task,
        seed=seed,
        progress=progress,
        config=car_reward.RewardFitConfig(features=REWARD_FEATURES),
    )


def train_highway_policy(
    task: Task,
    reward: str,
    *,
    model: Any,
    seed: int,
    timesteps: int,
    out_dir: Path,
    progress: ProgressCallback | None = None,
    on_episode: Any = None,
    provenance: dict[str, Any] | None = None,
) -> tuple[Path, Any]:
    """Train PPO on the task with `reward`; save `ppo_<reward>.pt` and its JSON (and the reward
    model for "learned"); return the policy's path and the trained model."""
    _, _, ppo = _learners()
    import torch

    from peg_studio.learn.rl.saved_policy import policy_spaces

    out_dir.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    config = ppo.PPOConfig()
    trained = ppo.train_ppo(
        lambda env_seed: make_training_env(task, reward, model),
        seed=seed,
        total_timesteps=timesteps,
        config=config,
        progress=progress,
        on_episode=on_episode,
    )
    path = out_dir / f"ppo_{reward}.pt"
    torch.save(trained.policy.state_dict(), path)
    reward_file = model.save(out_dir / REWARD_MODEL).name if model is not None else None
    ppo.write_metadata(
        path,
        {
            "task": task.name,
            "task_file_hash": task.file_hash,
            "reward": reward,
            "reward_model": reward_file,
            "seed": int(seed),
            "total_timesteps": int(timesteps),
            "trained_timesteps": int(trained.num_timesteps),
            "train_seconds": round(time.perf_counter() - started, 3),
            "ppo": {**config.__dict__, "net_arch": list(config.net_arch)},
            "spaces": policy_spaces(trained.observation_space, trained.action_space),
            "provenance": dict(provenance or {}),
            "versions": ppo.library_versions(),
        },
    )
    return path, trained


def load_highway_policy(path: str | Path, task: Task) -> tuple[Any, str, Any]:
    """A saved highway policy (rebuilt from its JSON, weights loaded as tensors), its reward
    source and its reward model (None for the expert reward)."""
    _, _, ppo = _learners()
    from stable_baselines3 import PPO

    from peg_studio.learn.rl.saved_policy import (
        check_policy_task,
        rebuild_policy,
        saved_reward_model,
    )

    path = Path(path)
    if path.suffix != ".pt":
        raise PegError(f"{path}: not a highway policy; train one (.pt, with its .json)")
    metadata = ppo.read_metadata(path)
    check_policy_task(path, metadata, task)
    reward = str(metadata["reward"])
    model = saved_reward_model(path, metadata)
    settings = dict(metadata["ppo"])
    settings["net_arch"] = tuple(settings["net_arch"])
    env = make_training_env(task, reward, model)
    try:
        policy = rebuild_policy(path, metadata, env, PPO, ppo.PPOConfig(**settings).sb3_kwargs())
    finally:
        env.close()
    return policy, reward, model


class HighwayRecipe:
    """The highway world's recipe, as `peg_studio.worlds.training` calls it."""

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
        timesteps = request.budget or DEFAULT_TIMESTEPS
        reward, model, edges = "expert", None, None
        if request.source != "expert":
            table = request.scores(sessions, task)
            edges = tuple(table.graph.edges)
            reward = "learned"
            model = fit_reward(
                task,
                sessions,
                table.scores,
                request.seed,
                PhaseProgress(progress, 0.0, 0.1, "reward fit"),
            )
        max_steps = config_from_mapping(HighwayConfig, task.env_config).max_steps
        on_episode = curve(timesteps // max_steps) if curve is not None else None
        path, trained = train_highway_policy(
            task,
            reward,
            model=model,
            seed=request.seed,
            timesteps=timesteps,
            out_dir=Path(out_dir),
            progress=PhaseProgress(progress, 0.1, 0.95, "PPO"),
            on_episode=on_episode,
            provenance={
                "reward_source": request.graph_name,
                "sessions": [str(Path(s.path).resolve()) for s in sessions],
            },
        )
        if on_episode is not None and hasattr(on_episode, "flush"):
            on_episode.flush()
        evaluation = evaluate_policy(
            trained,
            task,
            reward,
            model,
            episodes=HIGHWAY_TEST_EPISODES,
            seed=request.seed,
            progress=PhaseProgress(progress, 0.95, 1.0, "test episodes"),
        )
        written = [path.name, path.with_suffix(".json").name]
        if model is not None:
            written.append(REWARD_MODEL)
        return TrainedPolicy(
            path=path,
            written=tuple(written),
            evaluation=evaluation.summary(),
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
        """Deterministic episodes of a saved highway policy; episode i from seed + i."""
        policy, reward, model = load_highway_policy(policy_path, task)
        evaluation = evaluate_policy(
            policy,
            task,
            reward,
            model,
            episodes=episodes,
            seed=seed,
            frames=frames,
            progress=progress,
        )
        return real_time_rollouts(
            task,
            success=evaluation.success,
            violations=evaluation.violations,
            steps=evaluation.steps,
            returns=evaluation.returns,
            frames=evaluation.frames,
        )

    def reward_preview(self, task: Task, sessions: Sequence[Any], request: TrainRequest) -> None:
        """Nothing before training: the reward is fitted as training's first phase."""
        return None

    def trained_reward_map(self, task: Task, policy_path: Path) -> np.ndarray | None:
        """None: the highway's reward is a function of signals, not of a place to map."""
        return None


RECIPE = HighwayRecipe()
