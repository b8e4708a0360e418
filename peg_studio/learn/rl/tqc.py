"""TQC (sb3-contrib): an off-policy actor-critic with a distributional critic.

It stands in for the paper's D4PG on the mobile robot: both learn a
distribution of returns rather than its mean; TQC (Kuznetsov et al. 2020,
truncated quantile critics over SAC) is the maintained implementation for
stable-baselines3, which D4PG has none of. Training reports through the
project's progress convention and runs on one environment.

With `select_every`, the policy kept is not the last one but the best of those evaluated
every `select_every` steps on `select_episodes` seeded episodes of their own (seeds from
`select_seed`, away from any test seeds): TQC's policy swings from one checkpoint to the
next (docs/results/robot.md).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from peg_studio.errors import Cancelled, ConfigError
from peg_studio.learn.curve import EpisodeCallback
from peg_studio.progress import ProgressCallback

if TYPE_CHECKING:
    import gymnasium
    from sb3_contrib import TQC

    from peg_studio.learn.rl.callbacks import TrainingProgressCallback

__all__ = ["TQCConfig", "select_policy", "train_tqc"]


@dataclass(frozen=True)
class TQCConfig:
    """TQC hyperparameters; the defaults are the ones the robot experiment uses.

    A gradient step every `train_freq` environment steps (`gradient_steps` of them)
    keeps a training run within the robot's time budget on a shared CPU. `gamma` 0.995
    looks about 200 steps ahead, as far as the robot's longer drives take to the goal:
    with 0.99 the TQC policies stopped short of it. `target_entropy` (None: SB3's "auto",
    minus the action's dimension) -8 keeps the policy's noise small, so that the
    deterministic test policy drives the way the noisy one learnt to; `select_every` steps
    a checkpoint is tested on `select_episodes` episodes and the best kept
    (`select_policy`; 0: the last policy). The numbers: docs/results/robot.md.
    """

    learning_rate: float = 1e-3
    buffer_size: int = 200_000
    learning_starts: int = 1_000
    batch_size: int = 128
    gamma: float = 0.995
    tau: float = 0.02
    train_freq: int = 4
    gradient_steps: int = 1
    n_quantiles: int = 25
    top_quantiles_to_drop_per_net: int = 2
    n_critics: int = 2
    net_arch: tuple[int, ...] = (64, 64)
    target_entropy: float | None = -8.0
    select_every: int = 2_500
    select_episodes: int = 50
    select_seed: int = 30_000

    def __post_init__(self) -> None:
        names = ("buffer_size", "batch_size", "train_freq", "gradient_steps", "n_critics")
        for name in (*names, "select_episodes"):
            if getattr(self, name) < 1:
                raise ConfigError(f"TQC {name} must be >= 1, got {getattr(self, name)}")
        if not 0 <= self.top_quantiles_to_drop_per_net < self.n_quantiles:
            raise ConfigError("TQC must keep at least one quantile per critic")
        if not self.learning_rate > 0:
            raise ConfigError(f"TQC learning_rate must be > 0, got {self.learning_rate}")
        if self.select_every < 0:
            raise ConfigError(
                f"TQC select_every must be >= 0 (0: keep the last policy), got {self.select_every}"
            )

    def sb3_kwargs(self) -> dict[str, Any]:
        """Keyword arguments for `sb3_contrib.TQC`."""
        return {
            "learning_rate": self.learning_rate,
            "buffer_size": self.buffer_size,
            "learning_starts": self.learning_starts,
            "batch_size": self.batch_size,
            "gamma": self.gamma,
            "tau": self.tau,
            "train_freq": self.train_freq,
            "gradient_steps": self.gradient_steps,
            "top_quantiles_to_drop_per_net": self.top_quantiles_to_drop_per_net,
            "target_entropy": "auto" if self.target_entropy is None else self.target_entropy,
            "policy_kwargs": {
                "net_arch": list(self.net_arch),
                "n_quantiles": self.n_quantiles,
                "n_critics": self.n_critics,
            },
        }


def train_tqc(
    make_env: Callable[[int], gymnasium.Env[Any, Any]],
    *,
    seed: int,
    total_timesteps: int,
    config: TQCConfig | None = None,
    progress: ProgressCallback | None = None,
    on_episode: EpisodeCallback | None = None,
) -> TQC:
    """Train TQC on `make_env(0)`; returns the model. Raises `Cancelled` when `progress`
    returned False; `on_episode(episode, episode_return)` hears every training episode.

    With `config.select_every`, the model returned holds the best policy evaluated on
    `make_env(1)` (see `select_policy`); that env's `info` must carry `goal_reached` and
    `hard_violation`."""
    from sb3_contrib import TQC
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv

    from peg_studio.learn.rl.callbacks import TrainingProgressCallback

    config = config or TQCConfig()
    if total_timesteps < 1:
        raise ConfigError(f"total_timesteps must be >= 1, got {total_timesteps}")
    env = make_vec_env(lambda: make_env(0), n_envs=1, seed=seed, vec_env_cls=DummyVecEnv)
    model = TQC("MlpPolicy", env, seed=seed, device="cpu", verbose=0, **config.sb3_kwargs())
    callback = TrainingProgressCallback(
        progress, total_timesteps, on_episode=on_episode, agent="TQC"
    )
    try:
        if config.select_every:
            select_policy(model, make_env(1), total_timesteps, callback, config)
        else:
            model.learn(total_timesteps=total_timesteps, callback=callback)
    finally:
        env.close()
    if callback.cancelled:
        raise Cancelled(f"TQC training cancelled at {model.num_timesteps}/{total_timesteps} steps")
    return model


def select_policy(
    model: TQC,
    eval_env: gymnasium.Env[Any, Any],
    total_timesteps: int,
    callback: TrainingProgressCallback,
    config: TQCConfig,
) -> tuple[float, float]:
    """Train `model` in stretches of `config.select_every` steps, test each stretch's policy
    on `config.select_episodes` deterministic episodes of `eval_env` (seeds from
    `config.select_seed`) and leave the best one in `model`: the highest success (the goal
    without a hard violation, the two events both rewards end an episode on), then the
    highest mean return. Returns the best (success rate, mean return)."""
    from peg_studio.learn.rl.ppo import run_test_episodes

    best: tuple[float, float] | None = None
    best_weights: dict[str, Any] = {}
    try:
        while model.num_timesteps < total_timesteps and not callback.cancelled:
            stretch = min(config.select_every, total_timesteps - model.num_timesteps)
            model.learn(total_timesteps=stretch, callback=callback, reset_num_timesteps=False)
            if callback.cancelled or model.num_timesteps <= config.learning_starts:
                continue
            report = run_test_episodes(
                eval_env, model, episodes=config.select_episodes, seed=config.select_seed
            )
            score = (report.success_rate, float(report.returns.mean()))
            if best is None or score > best:
                best = score
                best_weights = {k: v.clone() for k, v in model.policy.state_dict().items()}
    finally:
        eval_env.close()
    if best_weights:
        model.policy.load_state_dict(best_weights)
    return best if best is not None else (0.0, 0.0)
