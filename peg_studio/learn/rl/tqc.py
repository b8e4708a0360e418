"""TQC (sb3-contrib): an off-policy actor-critic with a distributional critic.

It stands in for the paper's D4PG on the mobile robot: both learn a
distribution of returns rather than its mean; TQC (Kuznetsov et al. 2020,
truncated quantile critics over SAC) is the maintained implementation for
stable-baselines3, which D4PG has none of. Training reports through the
project's progress convention and runs on one environment.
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

__all__ = ["TQCConfig", "train_tqc"]


@dataclass(frozen=True)
class TQCConfig:
    """TQC hyperparameters; the defaults are the ones the robot experiment uses.

    A gradient step every `train_freq` environment steps (`gradient_steps` of them)
    keeps a training run within the robot's time budget on a shared CPU. `gamma` 0.995
    looks about 200 steps ahead, as far as the robot's longer drives take to the goal:
    with 0.99 the TQC policies stopped short of it (docs/results/robot.md).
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

    def __post_init__(self) -> None:
        for name in ("buffer_size", "batch_size", "train_freq", "gradient_steps", "n_critics"):
            if getattr(self, name) < 1:
                raise ConfigError(f"TQC {name} must be >= 1, got {getattr(self, name)}")
        if not 0 <= self.top_quantiles_to_drop_per_net < self.n_quantiles:
            raise ConfigError("TQC must keep at least one quantile per critic")
        if not self.learning_rate > 0:
            raise ConfigError(f"TQC learning_rate must be > 0, got {self.learning_rate}")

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
    returned False; `on_episode(episode, episode_return)` hears every training episode."""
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
    model.learn(total_timesteps=total_timesteps, callback=callback)
    env.close()
    if callback.cancelled:
        raise Cancelled(f"TQC training cancelled at {model.num_timesteps}/{total_timesteps} steps")
    return model
