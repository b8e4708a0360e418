"""The mobile robot's learning: its rewards, its observation for a network, PPO and TQC.

Rewards: the learned one (a `CarRewardModel` fitted to the scored demonstrations
on goal- and obstacle-relative features, so that it holds across the layouts
drawn per seed) through `LearnedRewardWrapper`, or the paper-style expert reward
through `ExpertRewardWrapper`: -50 x the change of distance to the goal, the
motors' power (the paper's 0.30 and 0.03 per unit of linear and angular action:
`power` / 100 W), -200 and the episode's end on a hard violation (an obstacle, a
wall or the area's edge), +100 on reaching the goal. Both rewards take the same
caution cost (`ClearanceCaution`, ours): a step that ends within `caution_m` of an
obstacle or wall costs `caution_cost` per metre inside that band, so that coming
close costs before the hard 0.7 m clearance breaks.

A policy is saved as its network's weights, ``<agent>_<reward>.pt`` (tensors
only, loaded with ``weights_only=True``), beside a JSON that says what it was
trained on and how to rebuild it (the car's format, `learn.rl.ppo`).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium
import numpy as np
from numpy.typing import NDArray

from peg_studio.errors import ConfigError, PegError
from peg_studio.learn.car_reward import RewardFitConfig, fit_car_reward, goal_states
from peg_studio.learn.car_reward_model import CarRewardModel
from peg_studio.learn.car_reward_wrappers import ExpertRewardWrapper, LearnedRewardWrapper
from peg_studio.learn.curve import EpisodeCallback
from peg_studio.learn.rl.ppo import (
    PPOConfig,
    RolloutReport,
    library_versions,
    read_metadata,
    run_test_episodes,
    train_ppo,
    write_metadata,
)
from peg_studio.learn.rl.saved_policy import (
    check_policy_task,
    policy_spaces,
    rebuild_policy,
    saved_reward_model,
)
from peg_studio.learn.rl.tqc import TQCConfig, train_tqc
from peg_studio.progress import ProgressCallback

if TYPE_CHECKING:
    from peg_studio.session import Session
    from peg_studio.tasks import Task

__all__ = [
    "AGENTS",
    "REWARDS",
    "REWARD_FIT",
    "ClearanceCaution",
    "RobotObservation",
    "RobotTrainingConfig",
    "fit_robot_reward",
    "make_robot_env",
    "rollout_robot_policy",
    "train_robot_policy",
]

AGENTS = ("ppo", "tqc")
REWARDS = ("learned", "expert")
REWARD_FIT = RewardFitConfig(features=("d_goal", "d_obs"), epochs=5)
"""The learned reward's fit: on the distance to the goal and to the nearest obstacle, which
mean the same on every layout (x and y do not, with obstacles and goal drawn per seed)."""
GOAL_STATE_COPIES = 40
"""How many times each goal-reaching drive's final state enters the fit at the best score
(`fit_robot_reward`): 12 left the fitted reward flat over the last metre, 40 made it rise
to the goal at every distance from the obstacles (docs/results/robot.md)."""
GOAL_SCALE_M = 10.0
LASER_SCALE_M = 5.0
"""Readings beyond this look alike to the policy: it steers by what is near."""
REWARD_FILE = "robot_reward.pt"


@dataclass(frozen=True)
class RobotTrainingConfig:
    """Everything besides the reward model that decides how a robot policy is trained.

    The learned reward: `learned_scale` x its progress, `goal_bonus` on the goal,
    `-penalty` on a hard violation. The expert reward: `expert_progress` x the
    metres of progress, `expert_power` x the power (W), `expert_goal_bonus`,
    `-expert_penalty`. Both: `-caution_cost` x (`caution_m` - d_obs) per step
    within `caution_m` of an obstacle or wall.
    """

    ppo: PPOConfig = field(default_factory=lambda: PPOConfig(n_envs=4, n_steps=256))
    tqc: TQCConfig = field(default_factory=TQCConfig)
    penalty: float = 200.0
    learned_scale: float = 300.0
    goal_bonus: float = 100.0
    step_cost: float = 0.0
    expert_progress: float = 50.0
    expert_power: float = 0.01
    expert_goal_bonus: float = 100.0
    expert_penalty: float = 200.0
    caution_m: float = 1.2
    caution_cost: float = 10.0

    def to_json(self) -> dict[str, Any]:
        document = asdict(self)
        document["ppo"]["net_arch"] = list(self.ppo.net_arch)
        document["tqc"]["net_arch"] = list(self.tqc.net_arch)
        return document

    @classmethod
    def from_json(cls, document: Mapping[str, Any]) -> RobotTrainingConfig:
        values = dict(document)
        ppo, tqc = dict(values.pop("ppo")), dict(values.pop("tqc"))
        ppo["net_arch"], tqc["net_arch"] = tuple(ppo["net_arch"]), tuple(tqc["net_arch"])
        return cls(ppo=PPOConfig(**ppo), tqc=TQCConfig(**tqc), **values)


def fit_robot_reward(
    sessions: Sequence[Session],
    scores: Sequence[float] | NDArray[np.float64],
    task: Task,
    *,
    seed: int,
    progress: ProgressCallback | None = None,
) -> CarRewardModel:
    """The learned reward: the car's fit (`REWARD_FIT`) with the final state of every drive
    that reached its goal (`GOAL_STATE_COPIES` times) rated as the best demonstration.

    The ramps rate a drive's last state at its score, but on the distance to the goal the
    goal's few states lie at the edge of the samples, and the fit alone peaked 0.5-1 m
    short of the goal, where the TQC policies stood still (docs/results/robot.md)."""
    return fit_car_reward(
        sessions,
        scores,
        task,
        seed=seed,
        progress=progress,
        config=REWARD_FIT,
        top_states=goal_states(sessions, REWARD_FIT.features, GOAL_STATE_COPIES),
    )


class RobotObservation(gymnasium.ObservationWrapper):
    """The robot's observation scaled for a network: the goal's distance over GOAL_SCALE_M
    and its bearing as (cos, sin), the twist as fractions of its limits, the laser readings
    over LASER_SCALE_M, capped at 1 (ours)."""

    def __init__(self, env: Any) -> None:
        super().__init__(env)
        config = env.unwrapped.config
        self._linear, self._angular = config.max_linear_m_s, config.max_angular_rad_s
        self.observation_space = gymnasium.spaces.Box(
            -3.0, 3.0, shape=(5 + config.laser_observed,), dtype=np.float32
        )

    def observation(self, observation: NDArray[np.float32]) -> NDArray[np.float32]:
        distance, bearing, v, omega = (float(x) for x in observation[:4])
        values = [
            min(distance / GOAL_SCALE_M, 3.0),
            np.cos(bearing),
            np.sin(bearing),
            v / self._linear,
            omega / self._angular,
        ]
        laser = np.minimum(observation[4:] / LASER_SCALE_M, 1.0)
        scaled: NDArray[np.float32] = np.concatenate([values, laser]).astype(np.float32)
        return scaled


class ClearanceCaution(gymnasium.Wrapper):
    """Takes `cost` per metre that a step ends inside the band of `caution_m` around the
    obstacles and walls: `reward - cost x max(0, caution_m - d_obs)` (ours). The hard
    clearance ends an episode only once broken; at full speed the robot covers 0.1 m a
    step, and the policies trained without this cost drove along the clearance's edge
    and broke it (docs/results/robot.md)."""

    def __init__(self, env: gymnasium.Env[Any, Any], caution_m: float, cost: float) -> None:
        super().__init__(env)
        if caution_m < 0 or cost < 0:
            raise ConfigError(
                f"caution_m and caution_cost must be >= 0, got {caution_m} and {cost}"
            )
        self.caution_m, self.cost = float(caution_m), float(cost)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        observation, reward, terminated, truncated, info = self.env.step(action)
        inside = max(0.0, self.caution_m - float(info["signals"]["d_obs"]))
        return observation, float(reward) - self.cost * inside, terminated, truncated, info


def _check(agent: str, reward: str, reward_model: object) -> None:
    if agent not in AGENTS:
        raise ConfigError(f"unknown agent {agent!r}; valid agents: {', '.join(AGENTS)}")
    if reward not in REWARDS:
        raise ConfigError(f"unknown reward {reward!r}; valid rewards: {', '.join(REWARDS)}")
    if reward == "learned" and reward_model is None:
        raise ConfigError("reward 'learned' needs a reward model (fit_car_reward or its file)")


def make_robot_env(
    task: Task,
    reward: str,
    *,
    reward_model: CarRewardModel | None = None,
    config: RobotTrainingConfig | None = None,
) -> RobotObservation:
    """The robot env as a learner sees it: the task's env inside the chosen reward wrapper,
    `RobotObservation` outermost; `info` carries `hard_violation` and `goal_reached` (the
    env's goal event: the soft low-power spec weighs in the reward, not in success)."""
    config = config or RobotTrainingConfig()
    env = task.make_env()
    if not hasattr(env.unwrapped, "laser"):
        env.close()
        raise ConfigError(f"task {task.name!r} is not a mobile-robot task")
    wrapped: gymnasium.Env[Any, Any]
    if reward == "learned":
        if reward_model is None:
            raise ConfigError("reward 'learned' needs a reward model")
        wrapped = LearnedRewardWrapper(
            env,
            reward_model,
            penalty=config.penalty,
            task=task,
            scale=config.learned_scale,
            goal_bonus=config.goal_bonus,
            step_cost=config.step_cost,
            goal_event="goal",
        )
    else:
        wrapped = ExpertRewardWrapper(
            env,
            penalty=config.expert_penalty,
            task=task,
            progress_weight=config.expert_progress,
            clearance_weight=0.0,
            goal_bonus=config.expert_goal_bonus,
            power_weight=config.expert_power,
            goal_event="goal",
        )
    return RobotObservation(ClearanceCaution(wrapped, config.caution_m, config.caution_cost))


def train_robot_policy(
    task: Task,
    agent: str,
    reward: str,
    *,
    reward_model: CarRewardModel | None = None,
    seed: int,
    total_timesteps: int,
    out_dir: str | Path,
    progress: ProgressCallback | None = None,
    config: RobotTrainingConfig | None = None,
    provenance: Mapping[str, Any] | None = None,
    on_episode: EpisodeCallback | None = None,
) -> Path:
    """Train `agent` ("ppo" or "tqc") on the robot task with the learned or the expert
    reward; writes `<agent>_<reward>.pt` and `.json` (and, for "learned", the reward model)
    to `out_dir` and returns the policy's path."""
    config = config or RobotTrainingConfig()
    _check(agent, reward, reward_model)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    reward_file = None
    if reward_model is not None and reward == "learned":
        reward_file = reward_model.save(out_dir / REWARD_FILE).name

    def make_env(env_seed: int) -> gymnasium.Env[Any, Any]:
        return make_robot_env(task, reward, reward_model=reward_model, config=config)

    started = time.perf_counter()
    cpu_started = time.process_time()
    if agent == "ppo":
        model: Any = train_ppo(
            make_env,
            seed=seed,
            total_timesteps=total_timesteps,
            config=config.ppo,
            progress=progress,
            on_episode=on_episode,
        )
    else:
        model = train_tqc(
            make_env,
            seed=seed,
            total_timesteps=total_timesteps,
            config=config.tqc,
            progress=progress,
            on_episode=on_episode,
        )
    seconds = round(time.perf_counter() - started, 3)
    cpu_seconds = round(time.process_time() - cpu_started, 3)
    import torch

    path = out_dir / f"{agent}_{reward}.pt"
    torch.save(model.policy.state_dict(), path)
    write_metadata(
        path,
        {
            "task": task.name,
            "task_file_hash": task.file_hash,
            "agent": agent,
            "reward": reward,
            "reward_model": reward_file,
            "reward_fit": reward_model.fit_info if reward_model is not None else None,
            "seed": int(seed),
            "total_timesteps": int(total_timesteps),
            "trained_timesteps": int(model.num_timesteps),
            "train_seconds": seconds,
            "train_cpu_seconds": cpu_seconds,
            "training": config.to_json(),
            "spaces": policy_spaces(model.observation_space, model.action_space),
            "provenance": dict(provenance or {}),
            "versions": library_versions(),
        },
    )
    return path


def _load_policy(path: Path, metadata: Mapping[str, Any], env: Any) -> Any:
    """The saved network in a PPO or TQC rebuilt from its JSON for the env's spaces."""
    config = RobotTrainingConfig.from_json(metadata["training"])
    if metadata.get("agent") == "tqc":
        from sb3_contrib import TQC

        return rebuild_policy(path, metadata, env, TQC, config.tqc.sb3_kwargs())
    from stable_baselines3 import PPO

    return rebuild_policy(path, metadata, env, PPO, config.ppo.sb3_kwargs())


def rollout_robot_policy(
    model_path: str | Path,
    task: Task,
    *,
    episodes: int,
    seed: int,
    frames: bool = False,
    progress: ProgressCallback | None = None,
) -> RolloutReport:
    """Deterministic episodes of a saved robot policy; episode i resets with `seed + i`
    (its layout drawn from that seed). Success: the goal without a hard violation."""
    if episodes < 1:
        raise ConfigError(f"episodes must be at least 1, got {episodes}")
    model_path = Path(model_path)
    if model_path.suffix != ".pt":
        raise PegError(f"{model_path}: not a robot policy; train one (.pt, with its .json)")
    metadata = read_metadata(model_path)
    check_policy_task(model_path, metadata, task)
    config = RobotTrainingConfig.from_json(metadata["training"])
    env = make_robot_env(
        task,
        str(metadata.get("reward")),
        reward_model=saved_reward_model(model_path, metadata),
        config=config,
    )
    try:
        policy = _load_policy(model_path, metadata, env)
        return run_test_episodes(
            env, policy, episodes=episodes, seed=seed, frames=frames, progress=progress
        )
    finally:
        env.close()
