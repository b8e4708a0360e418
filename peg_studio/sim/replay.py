"""A recorded episode stepped again through its env: from its seed, with its actions.

Sessions record the seed and every action, and the session format keeps them meaning what
they meant (its upgrader), so re-simulating gives back the env's own view of each step:
its terminations and truncations, which a session does not store, and its signals.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces

__all__ = ["Replayed", "env_action", "replay_actions"]


def env_action(env: Any, recorded: Any) -> Any:
    """A recorded (JSON-typed) action as the env's action space wants it."""
    if isinstance(env.action_space, spaces.Discrete):
        return int(recorded)
    return np.asarray(recorded, dtype=env.action_space.dtype)


@dataclass(frozen=True)
class Replayed:
    """An episode as the env stepped it: N + 1 observations and infos, N of the rest."""

    observations: list[Any]
    rewards: list[float]
    terminations: list[bool]
    truncations: list[bool]
    infos: list[dict[str, Any]]


def replay_actions(env: Any, seed: int | None, actions: Iterable[Any]) -> Replayed:
    """Reset `env` with `seed` and step `actions` (recorded values) until they run out or the
    episode ends; the caller compares the observations with the recorded ones."""
    observation, info = env.reset(seed=seed)
    replayed = Replayed([observation], [], [], [], [info])
    for action in actions:
        observation, reward, terminated, truncated, info = env.step(env_action(env, action))
        replayed.observations.append(observation)
        replayed.rewards.append(float(reward))
        replayed.terminations.append(bool(terminated))
        replayed.truncations.append(bool(truncated))
        replayed.infos.append(info)
        if terminated or truncated:
            break
    return replayed
