"""PPO (stable-baselines3) on the car, trained on the learned or on the expert reward.

Training reports through the project's progress convention (the SB3 callback
`TrainingProgressCallback` adapts it; returning False cancels), runs on one torch
thread so that it can share the machine with a UI, and saves the policy network's
weights (``ppo_<reward>.pt``, tensors only) beside a JSON that says what it was
trained on and how to rebuild it. `rollout_policy` replays a saved policy
headless, loading the weights with ``torch.load(weights_only=True)`` into a PPO
rebuilt from the JSON: a shared policy file cannot run code. An SB3 zip holds
pickled objects, which can; it is refused unless the caller trusts the file.
"""

from __future__ import annotations

import platform
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from peg_studio.errors import Cancelled, ConfigError, PegError
from peg_studio.learn.car_reward_model import CarRewardModel
from peg_studio.learn.car_reward_wrappers import (
    ExpertRewardWrapper,
    LearnedReward,
    LearnedRewardWrapper,
    RewardTerms,
    expert_reward,
)
from peg_studio.learn.curve import EpisodeCallback
from peg_studio.learn.rl.car_wrappers import CarObservation, ForwardGear
from peg_studio.learn.rl.policy_metadata import read_metadata, write_metadata
from peg_studio.learn.rl.saved_policy import (
    check_policy_task,
    policy_spaces,
    rebuild_policy,
    saved_reward_model,
)
from peg_studio.progress import ProgressCallback, report

if TYPE_CHECKING:
    import gymnasium
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecEnv

    from peg_studio.tasks import Task

__all__ = [
    "REWARD_SOURCES",
    "CarTrainingConfig",
    "PPOConfig",
    "RolloutReport",
    "demonstration_starts",
    "learning_env",
    "library_versions",
    "make_car_env",
    "make_car_vec_env",
    "read_metadata",
    "rollout_policy",
    "run_test_episodes",
    "train_car_policy",
    "train_ppo",
    "write_metadata",
]

REWARD_SOURCES = ("learned", "expert")
POLICY_SUFFIX = ".pt"
SB3_SUFFIX = ".zip"


@dataclass(frozen=True)
class PPOConfig:
    """PPO hyperparameters. The defaults are the car's earlier settings (8 envs x 128 steps,
    batch 256, 10 epochs), which the highway world trains with; the car trains with `CAR_PPO`.

    `n_steps` is per environment (a rollout is `n_envs * n_steps` steps);
    `net_arch` sizes the hidden layers of both the policy and the value network;
    `normalize_reward` has PPO learn from the rewards divided by a running estimate of
    the discounted return's standard deviation (SB3's `VecNormalize`, observations left
    as they are), so that the value network fits returns of about 1 rather than of
    the rewards' own size (the car's reach 100-200).
    """

    n_envs: int = 8
    n_steps: int = 128
    batch_size: int = 256
    n_epochs: int = 10
    learning_rate: float = 3e-4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    log_std_init: float = -1.0
    use_sde: bool = False
    sde_sample_freq: int = -1
    net_arch: tuple[int, ...] = (64, 64)
    normalize_reward: bool = False

    def __post_init__(self) -> None:
        for name in ("n_envs", "n_steps", "batch_size", "n_epochs"):
            if getattr(self, name) < 1:
                raise ConfigError(f"PPO {name} must be >= 1, got {getattr(self, name)}")
        if self.n_envs * self.n_steps < 2:
            raise ConfigError("PPO needs n_envs * n_steps >= 2 steps per rollout")
        if not self.learning_rate > 0:
            raise ConfigError(f"PPO learning_rate must be > 0, got {self.learning_rate}")

    def sb3_kwargs(self) -> dict[str, Any]:
        """Keyword arguments for `stable_baselines3.PPO`."""
        return {
            "n_steps": self.n_steps,
            "batch_size": min(self.batch_size, self.n_envs * self.n_steps),
            "n_epochs": self.n_epochs,
            "learning_rate": self.learning_rate,
            "gamma": self.gamma,
            "gae_lambda": self.gae_lambda,
            "clip_range": self.clip_range,
            "ent_coef": self.ent_coef,
            "use_sde": self.use_sde,
            "sde_sample_freq": self.sde_sample_freq,
            "policy_kwargs": {"net_arch": list(self.net_arch), "log_std_init": self.log_std_init},
        }


CAR_PPO = PPOConfig(n_envs=32, n_steps=64, batch_size=1024, n_epochs=5, normalize_reward=True)
"""The car's PPO: 32 cars stepped together x 64 steps, batch 1024, 5 epochs at 3e-4, rewards
normalized. A gradient step costs about the same at batch 1024 as at 256, so a step of
experience costs about a third of the CPU of 8 x 128, batch 256, 10 epochs; with the
rewards normalized the policy reaches the goal in about half the steps (docs/results/car.md)."""


def train_ppo(
    make_env: Callable[[int], gymnasium.Env[Any, Any]],
    *,
    seed: int,
    total_timesteps: int,
    config: PPOConfig | None = None,
    progress: ProgressCallback | None = None,
    on_episode: EpisodeCallback | None = None,
) -> PPO:
    """Train SB3 PPO on `config.n_envs` copies of `make_env(env_seed)`; returns the model.

    Raises `Cancelled` when `progress` returned False. `on_episode(episode,
    episode_return)` hears every finished training episode (a live learning curve).
    """
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv

    config = config or PPOConfig()
    _check_timesteps(total_timesteps)
    env = make_vec_env(
        lambda: make_env(0), n_envs=config.n_envs, seed=seed, vec_env_cls=DummyVecEnv
    )
    return _learn(env, seed, total_timesteps, config, progress, on_episode)


def learning_env(env: VecEnv, config: PPOConfig) -> VecEnv:
    """The env PPO learns from: `env`, inside a `VecNormalize` of its rewards only when
    `config.normalize_reward` (the policy sees the env's own observations either way)."""
    if not config.normalize_reward:
        return env
    from stable_baselines3.common.vec_env import VecNormalize

    return VecNormalize(env, norm_obs=False, norm_reward=True, gamma=config.gamma)


def _check_timesteps(total_timesteps: int) -> None:
    if total_timesteps < 1:
        raise ConfigError(f"total_timesteps must be >= 1, got {total_timesteps}")


@contextmanager
def _unchecked_distributions() -> Iterator[None]:
    """torch's distributions without their argument checks, while PPO learns.

    SB3 builds a Gaussian and takes its log-probability at every rollout step and
    minibatch; the checks (finite means, positive scales) cost about a sixth of a rollout
    step's policy call, and change no number: the trained weights are the same to the bit
    (docs/results/car.md)."""
    from torch.distributions import Distribution

    checked = Distribution._validate_args
    Distribution.set_default_validate_args(False)
    try:
        yield
    finally:
        Distribution.set_default_validate_args(checked)


def _learn(
    env: VecEnv,
    seed: int,
    total_timesteps: int,
    config: PPOConfig,
    progress: ProgressCallback | None,
    on_episode: EpisodeCallback | None,
) -> PPO:
    """PPO with `config` on the vectorized `env` (seeded from `seed`), then `env` closed."""
    from stable_baselines3 import PPO

    from peg_studio.learn.rl.callbacks import TrainingProgressCallback

    env = learning_env(env, config)
    model = PPO("MlpPolicy", env, seed=seed, device="cpu", verbose=0, **config.sb3_kwargs())
    callback = TrainingProgressCallback(progress, total_timesteps, on_episode=on_episode)
    with _unchecked_distributions():
        model.learn(total_timesteps=total_timesteps, callback=callback)
    env.close()
    if callback.cancelled:
        raise Cancelled(f"PPO training cancelled at {model.num_timesteps}/{total_timesteps} steps")
    return model


@dataclass
class RolloutReport:
    """Outcome of headless test episodes of a policy.

    `success[i]`: episode i reached the goal without a hard violation;
    `violations[i]`: it violated a hard spec; `returns` in the training
    reward's units when known, else the env's own; `steps` per episode;
    `frames`: per-episode lists of `RecordingCanvas` when asked for.
    """

    success: NDArray[np.bool_]
    violations: NDArray[np.bool_]
    returns: NDArray[np.float64]
    steps: NDArray[np.int64]
    frames: list[list[Any]] | None = None
    seeds: list[int] = field(default_factory=list)

    @property
    def success_rate(self) -> float:
        return float(np.mean(self.success)) if len(self.success) else 0.0

    @property
    def violation_rate(self) -> float:
        return float(np.mean(self.violations)) if len(self.violations) else 0.0

    @property
    def mean_steps(self) -> float:
        return float(np.mean(self.steps)) if len(self.steps) else 0.0

    def summary(self) -> dict[str, float]:
        """Python scalars for JSON and tables."""
        return {
            "episodes": len(self.success),
            "success_rate": self.success_rate,
            "violation_rate": self.violation_rate,
            "mean_steps": self.mean_steps,
            "mean_return": float(np.mean(self.returns)) if len(self.returns) else 0.0,
        }


def library_versions() -> dict[str, str]:
    """Versions that decide whether a saved policy reproduces."""
    import gymnasium
    import stable_baselines3
    import torch

    import peg_studio

    return {
        "peg_studio": getattr(peg_studio, "__version__", "unknown"),
        "stable_baselines3": stable_baselines3.__version__,
        "torch": torch.__version__,
        "gymnasium": gymnasium.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
    }


def _elapsed(started: float) -> float:
    return round(time.perf_counter() - started, 3)


@dataclass(frozen=True)
class CarTrainingConfig:
    """Everything besides the reward model that decides how a car policy is trained.

    `max_episode_steps` caps an episode (the demonstrations take about half
    of it); `learned_scale` multiplies the learned reward's progress and
    `forfeit` takes it back on a violation (see `LearnedRewardWrapper`);
    `penalty` is the hard-violation penalty P, 0 by default (ours): a violation
    still ends the episode, which costs the rest of the route and the goal bonus,
    but at P = 50 the early exploration, whose straight drive from the start meets
    the obstacle's 3 m margin, learned that moving at all risks -50 and PPO braked
    to a stop (parked) on most seeds at `CAR_PPO`, on either reward; `forward_only` keeps the gear
    forward (see `ForwardGear`); `batched` steps the `ppo.n_envs` cars together
    (`CarVecEnv`) instead of one wrapped env each, the same episodes faster;
    `expert_path` measures the expert reward's progress along a path round the
    obstacles (see `ExpertRewardWrapper`; off: not yet shown to help, docs/results/car.md);
    `demo_start_share` of the batched training episodes begin at a state the demonstrations
    drove through, when training is given them (`demonstration_starts`; the test episodes
    begin at the task's start).
    """

    ppo: PPOConfig = CAR_PPO
    forward_only: bool = True
    penalty: float = 0.0
    learned_scale: float = 300.0
    goal_bonus: float = 50.0
    step_cost: float = 0.0
    forfeit: bool = False
    max_episode_steps: int = 200
    batched: bool = True
    expert_path: bool = False
    demo_start_share: float = 0.5

    def __post_init__(self) -> None:
        if self.max_episode_steps < 1:
            raise ConfigError(f"max_episode_steps must be >= 1, got {self.max_episode_steps}")
        if not 0.0 <= self.demo_start_share <= 1.0:
            raise ConfigError(f"demo_start_share must be in [0, 1], got {self.demo_start_share}")

    def to_json(self) -> dict[str, Any]:
        document = asdict(self)
        document["ppo"]["net_arch"] = list(self.ppo.net_arch)
        return document

    @classmethod
    def from_json(cls, document: Mapping[str, Any]) -> CarTrainingConfig:
        ppo = dict(document["ppo"])
        ppo["net_arch"] = tuple(ppo["net_arch"])
        return cls(
            ppo=PPOConfig(**ppo),
            penalty=float(document["penalty"]),
            learned_scale=float(document["learned_scale"]),
            max_episode_steps=int(document["max_episode_steps"]),
            forfeit=bool(document["forfeit"]),
            forward_only=bool(document["forward_only"]),
            goal_bonus=float(document["goal_bonus"]),
            step_cost=float(document.get("step_cost", 0.0)),
            batched=bool(document.get("batched", False)),
            expert_path=bool(document.get("expert_path", False)),
            demo_start_share=float(document.get("demo_start_share", 0.0)),
        )


def make_car_env(
    task: Task,
    reward: str,
    *,
    reward_model: Any = None,
    config: CarTrainingConfig | None = None,
    seed: int | None = None,
) -> CarObservation:
    """The car env as PPO sees it: the task's env, capped, inside the chosen reward wrapper
    (`LearnedRewardWrapper` or `ExpertRewardWrapper`), `ForwardGear` when `forward_only`,
    and `CarObservation` outermost. `info` carries `hard_violation` and `goal_reached`."""
    config = config or CarTrainingConfig()
    _check_reward_source(reward, reward_model)
    env = _driving_env(task, config, seed)
    if reward == "learned":
        env = LearnedRewardWrapper(
            env,
            reward_model,
            penalty=config.penalty,
            task=task,
            scale=config.learned_scale,
            forfeit=config.forfeit,
            goal_bonus=config.goal_bonus,
            step_cost=config.step_cost,
        )
    else:
        env = ExpertRewardWrapper(
            env,
            penalty=config.penalty,
            task=task,
            goal_bonus=config.goal_bonus,
            step_cost=config.step_cost,
            path=config.expert_path,
        )
    if config.forward_only:
        env = ForwardGear(env)
    return CarObservation(env)


def make_car_vec_env(
    task: Task,
    reward: str,
    *,
    reward_model: Any = None,
    config: CarTrainingConfig | None = None,
    starts: NDArray[np.float64] | None = None,
) -> VecEnv:
    """`config.ppo.n_envs` of `make_car_env`'s envs as one `CarVecEnv` (stepped together);
    with `starts` (`demonstration_starts`), `config.demo_start_share` of its episodes begin
    at one of them."""
    from peg_studio.learn.rl.car_vec_env import CarVecEnv

    config = config or CarTrainingConfig()
    _check_reward_source(reward, reward_model)
    n = config.ppo.n_envs
    env = _driving_env(task, config, None)
    car = env.unwrapped
    if not hasattr(car, "batch"):
        env.close()
        raise ConfigError(f"task {task.name!r} has no batched env; train it with batched = false")
    terms: RewardTerms
    if reward == "learned":
        terms = LearnedReward(
            reward_model,
            n,
            scale=config.learned_scale,
            forfeit=config.forfeit,
            goal_bonus=config.goal_bonus,
        )
    else:
        terms = expert_reward(n, car, goal_bonus=config.goal_bonus, path=config.expert_path)
    cars = car.batch(n)
    env.close()
    return CarVecEnv(
        task,
        cars,
        terms,
        penalty=config.penalty,
        step_cost=config.step_cost,
        forward_only=config.forward_only,
        starts=starts,
        start_share=config.demo_start_share,
    )


def demonstration_starts(sessions: Sequence[Any]) -> NDArray[np.float64]:
    """The car states (rows of the env's observation) the recorded drives passed through,
    each drive's last state (where it ended: the goal or a violation) left out."""
    rows = [np.asarray(session.observations, dtype=np.float64)[:-1] for session in sessions]
    return np.concatenate(rows) if rows else np.zeros((0, 0))


def _driving_env(
    task: Task, config: CarTrainingConfig, seed: int | None
) -> gymnasium.Env[Any, Any]:
    """The task's env capped at the episode length; ConfigError for a task that is not driven."""
    env = task.make_env(seed=seed, max_steps=config.max_episode_steps)
    if not hasattr(env.unwrapped, "action_from_controls"):
        env.close()
        raise ConfigError(
            f"task {task.name!r} is not a driving task; PPO here trains the car's tasks"
        )
    return env


def _check_reward_source(reward: str, reward_model: object) -> None:
    if reward not in REWARD_SOURCES:
        raise ConfigError(f"unknown reward {reward!r}; valid rewards: {', '.join(REWARD_SOURCES)}")
    if reward == "learned" and reward_model is None:
        raise ConfigError("reward 'learned' needs a reward model (fit_car_reward or its file)")


def train_car_policy(
    task: Task,
    reward: str = "learned",
    *,
    reward_model: Any = None,
    seed: int,
    total_timesteps: int,
    out_dir: str | Path,
    progress: ProgressCallback | None = None,
    config: CarTrainingConfig | None = None,
    provenance: Mapping[str, Any] | None = None,
    on_episode: EpisodeCallback | None = None,
    starts: NDArray[np.float64] | None = None,
) -> Path:
    """Train PPO on the car task with the learned or the expert reward; returns the policy.

    Parameters
    ----------
    task : a car `Task`.
    reward : "learned" (progress in `reward_model`) or "expert" (`ExpertRewardWrapper`).
    reward_model : `CarRewardModel`, or the path of a saved one; copied beside the policy.
    seed, total_timesteps : PPO's seed and training length.
    out_dir : gets `ppo_<reward>.pt` (the policy network's weights), `ppo_<reward>.json`
        (what it was trained on: task, reward source, seed, timesteps, settings, the
        spaces, versions, and `provenance`, e.g. graph weights and demonstrations) and,
        for "learned", `car_reward.pt`.
    progress : `progress(done, total, message)`; False cancels (raises `Cancelled`).
    config : `CarTrainingConfig` (PPO hyperparameters, penalty, episode cap).
    on_episode : `on_episode(episode, episode_return)` per finished training episode.
    starts : states the demonstrations drove through (`demonstration_starts`), where
        `config.demo_start_share` of the batched training episodes begin.
    """
    config = config or CarTrainingConfig()
    _check_reward_source(reward, reward_model)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    reward_file = None
    if reward == "learned":
        if not isinstance(reward_model, CarRewardModel):
            reward_model = CarRewardModel.load(reward_model)
        reward_file = reward_model.save(out_dir / "car_reward.pt").name
    started = time.perf_counter()
    if config.batched:
        _check_timesteps(total_timesteps)
        vec_env = make_car_vec_env(
            task, reward, reward_model=reward_model, config=config, starts=starts
        )
        model = _learn(vec_env, seed, total_timesteps, config.ppo, progress, on_episode)
    else:
        model = train_ppo(
            lambda env_seed: make_car_env(task, reward, reward_model=reward_model, config=config),
            seed=seed,
            total_timesteps=total_timesteps,
            config=config.ppo,
            progress=progress,
            on_episode=on_episode,
        )
    seconds = _elapsed(started)
    import torch

    path = out_dir / f"ppo_{reward}{POLICY_SUFFIX}"
    torch.save(model.policy.state_dict(), path)
    write_metadata(
        path,
        {
            "task": task.name,
            "task_file_hash": task.file_hash,
            "reward": reward,
            "reward_model": reward_file,
            "reward_fit": reward_model.fit_info if reward == "learned" else None,
            "seed": int(seed),
            "total_timesteps": int(total_timesteps),
            "trained_timesteps": int(model.num_timesteps),
            "train_seconds": seconds,
            "training": config.to_json(),
            "spaces": policy_spaces(model.observation_space, model.action_space),
            "provenance": dict(provenance or {}),
            "versions": library_versions(),
        },
    )
    return path


def rollout_policy(
    model_path: str | Path,
    task: Task,
    *,
    episodes: int,
    seed: int,
    frames: bool = False,
    progress: ProgressCallback | None = None,
    trust: bool = False,
) -> RolloutReport:
    """Run `episodes` deterministic episodes of a saved car policy; episode i resets with
    `seed + i`. Success: the goal reached without a hard violation. Returns are in the
    reward the policy was trained on; `frames` keeps a `RecordingCanvas` per step.
    `trust` allows an SB3 zip (which runs code when loaded): only for a file the user made.
    """
    if episodes < 1:
        raise ConfigError(f"episodes must be at least 1, got {episodes}")
    model_path = Path(model_path)
    _check_policy_file(model_path, trust)
    metadata = read_metadata(model_path)
    check_policy_task(model_path, metadata, task)
    if not model_path.exists():
        raise PegError(f"{model_path}: no such policy file")
    reward = metadata["reward"]
    config = CarTrainingConfig.from_json(metadata["training"])
    env = make_car_env(
        task, reward, reward_model=saved_reward_model(model_path, metadata), config=config
    )
    policy = _load_policy(model_path, metadata, env, config)
    try:
        return run_test_episodes(
            env, policy, episodes=episodes, seed=seed, frames=frames, progress=progress
        )
    finally:
        env.close()


def run_test_episodes(
    env: Any,
    policy: Any,
    *,
    episodes: int,
    seed: int,
    frames: bool = False,
    progress: ProgressCallback | None = None,
) -> RolloutReport:
    """Deterministic episodes of `policy` (an SB3 model) in `env`, a training env whose
    `info` carries `hard_violation` and `goal_reached`; episode i resets with `seed + i`."""
    from peg_studio.sim.canvas import RecordingCanvas

    success, violations, returns, steps = [], [], [], []
    episode_frames: list[list[Any]] = []
    for episode in range(episodes):
        observation, info = env.reset(seed=seed + episode)
        canvases = []
        if frames:
            canvases.append(_draw(env, RecordingCanvas))
        total, count, violated, reached = 0.0, 0, False, False
        while True:
            action, _ = policy.predict(observation, deterministic=True)
            observation, reward_value, terminated, truncated, info = env.step(action)
            total += float(reward_value)
            count += 1
            violated = violated or info["hard_violation"]
            reached = reached or info["goal_reached"]
            if frames:
                canvases.append(_draw(env, RecordingCanvas))
            if terminated or truncated:
                break
        success.append(reached and not violated)
        violations.append(violated)
        returns.append(total)
        steps.append(count)
        if frames:
            episode_frames.append(canvases)
        report(progress, episode + 1, episodes, "test episodes")
    return RolloutReport(
        success=np.array(success, dtype=bool),
        violations=np.array(violations, dtype=bool),
        returns=np.array(returns, dtype=float),
        steps=np.array(steps, dtype=int),
        frames=episode_frames if frames else None,
        seeds=[seed + episode for episode in range(episodes)],
    )


def _check_policy_file(path: Path, trust: bool) -> None:
    """Refuse what could run code when loaded: an SB3 zip unless trusted, any other file."""
    if path.suffix == POLICY_SUFFIX or (path.suffix == SB3_SUFFIX and trust):
        return
    if path.suffix == SB3_SUFFIX:
        raise PegError(
            f"{path}: an SB3 zip holds pickled objects, which run code when loaded; "
            f"pass --trust only if you made this file, or train again for a {POLICY_SUFFIX} policy"
        )
    raise PegError(f"{path}: not a car policy; train one ({POLICY_SUFFIX}, with its .json)")


def _load_policy(
    path: Path, metadata: Mapping[str, Any], env: Any, config: CarTrainingConfig
) -> PPO:
    """A trusted SB3 zip as SB3 loads it; else the PPO rebuilt from the JSON with its weights."""
    from stable_baselines3 import PPO

    if path.suffix == SB3_SUFFIX:
        return PPO.load(path, device="cpu")
    model: PPO = rebuild_policy(path, metadata, env, PPO, config.ppo.sb3_kwargs())
    return model


def _draw(env: Any, canvas_class: type) -> Any:
    canvas = canvas_class()
    env.unwrapped.draw(canvas)
    return canvas
