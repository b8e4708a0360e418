"""PPO (stable-baselines3) on the car, trained on the learned or on the expert reward.

Training reports through the project's progress convention (an SB3 callback
adapts it; returning False cancels), runs on one torch thread so that it can
share the machine with a UI, and saves an SB3 zip beside a JSON that says what
the policy was trained on. `rollout_policy` replays a saved policy headless.
"""

from __future__ import annotations

import json
import platform
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from peg_studio.errors import Cancelled, ConfigError, PegError
from peg_studio.progress import ProgressCallback

__all__ = [
    "REWARD_SOURCES",
    "PPOConfig",
    "RolloutReport",
    "library_versions",
    "make_progress_callback",
    "read_metadata",
    "train_ppo",
    "write_metadata",
]

REWARD_SOURCES = ("learned", "expert")
METADATA_FORMAT = "peg-studio-policy"
METADATA_VERSION = 1


@dataclass(frozen=True)
class PPOConfig:
    """PPO hyperparameters; the defaults are the ones the car experiment uses.

    `n_steps` is per environment (a rollout is `n_envs * n_steps` steps);
    `net_arch` sizes the hidden layers of both the policy and the value network.
    """

    n_envs: int = 8
    n_steps: int = 256
    batch_size: int = 256
    n_epochs: int = 10
    learning_rate: float = 3e-4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    net_arch: tuple[int, ...] = (64, 64)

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
            "policy_kwargs": {"net_arch": list(self.net_arch)},
        }


def make_progress_callback(
    progress: ProgressCallback | None, total_timesteps: int, *, every: int = 1000
) -> Any:
    """An SB3 `BaseCallback` that calls `progress(done, total, message)`; False stops training."""
    from stable_baselines3.common.callbacks import BaseCallback

    class _Adapter(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.cancelled = False
            self._next_report = 0

        def _on_training_start(self) -> None:
            self._next_report = self.num_timesteps

        def _on_step(self) -> bool:
            if progress is None or self.num_timesteps < self._next_report:
                return True
            self._next_report = self.num_timesteps + every
            done = min(self.num_timesteps, total_timesteps)
            if progress(done, total_timesteps, "training PPO") is False:
                self.cancelled = True
                return False
            return True

        def _on_training_end(self) -> None:
            if progress is not None and not self.cancelled:
                done = min(self.num_timesteps, total_timesteps)
                if progress(done, total_timesteps, "training PPO") is False:
                    self.cancelled = True

    return _Adapter()


def train_ppo(
    make_env: Callable[[int], Any],
    *,
    seed: int,
    total_timesteps: int,
    config: PPOConfig | None = None,
    progress: ProgressCallback | None = None,
) -> Any:
    """Train SB3 PPO on `config.n_envs` copies of `make_env(env_seed)`; returns the model.

    Raises `Cancelled` when `progress` returned False.
    """
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv

    config = config or PPOConfig()
    if total_timesteps < 1:
        raise ConfigError(f"total_timesteps must be >= 1, got {total_timesteps}")
    torch.set_num_threads(1)
    env = make_vec_env(
        lambda: make_env(0), n_envs=config.n_envs, seed=seed, vec_env_cls=DummyVecEnv
    )
    model = PPO("MlpPolicy", env, seed=seed, device="cpu", verbose=0, **config.sb3_kwargs())
    callback = make_progress_callback(progress, total_timesteps)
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

    success: np.ndarray
    violations: np.ndarray
    returns: np.ndarray
    steps: np.ndarray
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


def write_metadata(model_path: Path, metadata: Mapping[str, Any]) -> Path:
    """Write the JSON that sits beside a policy zip (`policy.zip` -> `policy.json`)."""
    path = model_path.with_suffix(".json")
    document = {"format": METADATA_FORMAT, "version": METADATA_VERSION, **metadata}
    path.write_text(json.dumps(document, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    return path


def read_metadata(model_path: str | Path) -> dict[str, Any]:
    """The JSON beside a policy zip; names the file when it is missing or not ours."""
    path = Path(model_path).with_suffix(".json")
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise PegError(
            f"{path}: missing; a policy zip needs the JSON written beside it by training"
        ) from None
    except json.JSONDecodeError as error:
        raise PegError(f"{path}: not valid JSON ({error.msg} at line {error.lineno})") from None
    if not isinstance(document, dict) or document.get("format") != METADATA_FORMAT:
        raise PegError(f"{path}: not a PeG Studio policy description")
    return document


def _elapsed(started: float) -> float:
    return round(time.perf_counter() - started, 3)
