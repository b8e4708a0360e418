"""A recorded episode stepped again through its env: from its seed, with its actions.

Sessions record the seed and every action, and the session format keeps them meaning what
they meant (its upgrader), so re-simulating gives back the env's own view of each step:
the state the studio's playback and `peg-studio video` draw, and the terminations and
truncations, which a session does not store.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces

__all__ = ["Replayed", "env_action", "replay_actions", "resimulate"]

Transition = tuple[Any, float, bool, bool, dict[str, Any]]
"""(observation, reward, terminated, truncated, info) after a reset or a step."""


def env_action(env: Any, recorded: Any) -> Any:
    """A recorded (JSON-typed) action as the env's action space wants it."""
    if isinstance(env.action_space, spaces.Discrete):
        return int(recorded)
    return np.asarray(recorded, dtype=env.action_space.dtype)


def resimulate(env: Any, seed: int | None, actions: Iterable[Any]) -> Iterator[dict[str, Any]]:
    """The info after the reset and after every step, yielded while the env is in that state
    (so that it draws it)."""
    for *_, info in _transitions(env, seed, actions):
        yield info


@dataclass(frozen=True)
class Replayed:
    """An episode as the env stepped it: N + 1 observations and infos, N of the rest."""

    observations: list[Any]
    rewards: list[float]
    terminations: list[bool]
    truncations: list[bool]
    infos: list[dict[str, Any]]


def replay_actions(env: Any, seed: int | None, actions: Iterable[Any]) -> Replayed:
    """The whole re-simulated episode; the caller compares its observations with the
    recorded ones."""
    transitions = _transitions(env, seed, actions)
    observation, _, _, _, info = next(transitions)
    replayed = Replayed([observation], [], [], [], [info])
    for observation, reward, terminated, truncated, info in transitions:
        replayed.observations.append(observation)
        replayed.rewards.append(reward)
        replayed.terminations.append(terminated)
        replayed.truncations.append(truncated)
        replayed.infos.append(info)
    return replayed


def _transitions(env: Any, seed: int | None, actions: Iterable[Any]) -> Iterator[Transition]:
    """Reset `env` with `seed` (its transition has reward 0), then step it with each recorded
    action until they run out or the episode ends."""
    observation, info = env.reset(seed=seed)
    yield observation, 0.0, False, False, info
    for action in actions:
        observation, reward, terminated, truncated, info = env.step(env_action(env, action))
        yield observation, float(reward), bool(terminated), bool(truncated), info
        if terminated or truncated:
            return
