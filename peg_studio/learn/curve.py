"""Live learning curves: a learner reports each finished episode's return as it trains.

Beside `progress` (peg_studio.progress), a learner takes an optional
`on_episode(episode, episode_return)` callable, called once per finished
episode (counted from 0) with the return that episode earned. A per-episode
stream is too fine to plot or to send between processes, so `LearningCurve`
sums it and emits one block mean every `block` episodes: a few hundred points
however long training runs, at the cost of an addition per episode.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from peg_studio.errors import ConfigError

__all__ = ["EpisodeCallback", "LearningCurve"]

EpisodeCallback = Callable[[int, float], None]
"""`on_episode(episode, episode_return)`: one finished episode (from 0) and its return."""


class LearningCurve:
    """An `on_episode` sink that emits `emit(episodes_done, mean_return)` once per block.

    The x of a point is the number of episodes finished at the block's end, so
    the points of a run line up with its episode count; `flush` emits the last,
    partial block when training ends (or is cancelled) between two blocks.
    """

    def __init__(self, emit: Callable[[float, float], None], block: int = 1) -> None:
        if block < 1:
            raise ConfigError(f"a learning curve block needs at least 1 episode, got {block}")
        self.emit = emit
        self.block = block
        self._sum = 0.0
        self._count = 0
        self._episodes = 0

    @classmethod
    def with_points(
        cls, emit: Callable[[float, float], None], episodes: int, points: int
    ) -> LearningCurve:
        """A curve of at most `points` block means over a run of `episodes` episodes."""
        return cls(emit, block=max(1, math.ceil(episodes / max(1, points))))

    def __call__(self, episode: int, episode_return: float) -> None:
        self._sum += episode_return
        self._count += 1
        self._episodes = episode + 1
        if self._count >= self.block:
            self.flush()

    def flush(self) -> None:
        """Emit the mean of the episodes since the last point, if there are any."""
        if self._count:
            self.emit(float(self._episodes), self._sum / self._count)
            self._sum = 0.0
            self._count = 0
