"""Re-simulating a recorded demonstration: the env reset with the recorded seed, then stepped
with the recorded actions, so the studio's playback and `peg-studio video` see its every state."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import Any

import numpy as np
from gymnasium import spaces

__all__ = ["env_action", "resimulate"]


def env_action(env: Any, recorded: Any) -> Any:
    """A recorded (JSON-typed) action as the env's action space wants it."""
    if isinstance(env.action_space, spaces.Discrete):
        return int(recorded)
    return np.asarray(recorded, dtype=env.action_space.dtype)


def resimulate(env: Any, seed: int | None, actions: Iterable[Any]) -> Iterator[dict[str, Any]]:
    """Reset `env` with `seed`, then step it with each recorded action; yields the info after
    the reset and after every step (the env shows that state when it draws)."""
    _, info = env.reset(seed=seed)
    yield info
    for action in actions:
        _, _, _, _, info = env.step(env_action(env, action))
        yield info
