"""stable-baselines3 callbacks that connect SB3 training to the project's progress and
learning-curve conventions; importing this module imports SB3 and torch.
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecNormalize

from peg_studio.errors import ConfigError
from peg_studio.learn.curve import EpisodeCallback
from peg_studio.progress import ProgressCallback

__all__ = ["TrainingProgressCallback"]


class TrainingProgressCallback(BaseCallback):
    """Calls `progress(done, total_timesteps, "training <agent>")` every `every` steps and
    at the end; when it returns False, training stops and `cancelled` is set.

    With `on_episode`, it also sums each environment's rewards (the env's own, before
    a `VecNormalize` scales them for PPO and before PPO's time-limit bootstrap) and calls
    `on_episode(episode, episode_return)` for every training episode that ends.
    """

    def __init__(
        self,
        progress: ProgressCallback | None,
        total_timesteps: int,
        *,
        every: int = 1000,
        on_episode: EpisodeCallback | None = None,
        agent: str = "PPO",
    ) -> None:
        super().__init__()
        if every < 1:
            raise ConfigError(f"progress must be reported every >= 1 steps, got {every}")
        self.progress = progress
        self.total_timesteps = total_timesteps
        self.every = every
        self.on_episode = on_episode
        self.agent = agent
        self.cancelled = False
        self._next_report = 0
        self._episodes = 0
        self._returns: np.ndarray | None = None

    def _on_training_start(self) -> None:
        self._next_report = self.num_timesteps

    def _on_step(self) -> bool:
        if self.on_episode is not None:
            rewards = self.locals["rewards"]
            if isinstance(self.training_env, VecNormalize):
                rewards = self.training_env.get_original_reward()
            self._report_episodes(self.on_episode, rewards, self.locals["dones"])
        if self.progress is None or self.num_timesteps < self._next_report:
            return True
        self._next_report = self.num_timesteps + self.every
        return self._report_progress(self.progress)

    def _on_training_end(self) -> None:
        if self.progress is not None and not self.cancelled:
            self._report_progress(self.progress)

    def _report_progress(self, progress: ProgressCallback) -> bool:
        done = min(self.num_timesteps, self.total_timesteps)
        if progress(done, self.total_timesteps, f"training {self.agent}") is False:
            self.cancelled = True
        return not self.cancelled

    def _report_episodes(
        self, on_episode: EpisodeCallback, rewards: np.ndarray, dones: np.ndarray
    ) -> None:
        if self._returns is None:
            self._returns = np.zeros(len(rewards))
        self._returns += rewards
        for index in np.flatnonzero(dones):
            on_episode(self._episodes, float(self._returns[index]))
            self._episodes += 1
            self._returns[index] = 0.0
