"""Synthetic demonstrators: scripted "people" for experiments, examples and tests.

A demonstrator sees what a person sees (the observation and the step's info)
and answers with an *intent*, the same thing a person's input produces (a
clicked cell, car controls, ...). It also knows how its intent becomes the env
action (`to_action`) and which raw device values a session records for it
(`raw`). Each world provides its own (`World.make_demonstrator`); this module
holds what they share: the protocol, one episode's record and the loop that
plays it. All randomness comes from the seed the demonstrator was made with.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    import gymnasium

__all__ = ["Demonstrator", "Rollout", "run_demonstrator"]


class Demonstrator(Protocol):
    """What an input source and the experiments need from a scripted demonstrator."""

    label: str
    """Recorded as the session's operator, e.g. "synthetic:good"."""

    def reset(self, observation: Any, info: Mapping[str, Any]) -> None: ...

    def act(self, observation: Any, info: Mapping[str, Any]) -> Any: ...

    def to_action(self, intent: Any) -> Any:
        """The env action for an intent; ConfigError when the env cannot take it."""
        ...

    def raw(self, intent: Any) -> dict[str, Any]:
        """The raw device values a session records for an intent, as a device gives them."""
        ...


@dataclass(frozen=True)
class Rollout:
    """One synthetic demonstration: signals with one sample per state (reset included).

    `signals[name]` has `steps + 1` float64 samples; `actions` has `steps`;
    `observations` `steps + 1`; `outcome` is "terminated", "truncated" or "stopped"
    (the step cap of `run_demonstrator` was reached first).
    """

    label: str
    signals: Mapping[str, NDArray[np.float64]]
    params: Mapping[str, float]
    observations: tuple[Any, ...]
    actions: tuple[Any, ...]
    intents: tuple[Any, ...]
    rewards: NDArray[np.float64]
    final_info: Mapping[str, Any]
    outcome: str

    @property
    def steps(self) -> int:
        return len(self.actions)


def run_demonstrator(
    env: gymnasium.Env[Any, Any],
    demonstrator: Demonstrator,
    *,
    seed: int,
    max_steps: int | None = None,
) -> Rollout:
    """Play one episode of `env` from `reset(seed=seed)` with `demonstrator`."""
    observation, info = env.reset(seed=seed)
    demonstrator.reset(observation, info)
    params = dict(info.get("params", {}))
    samples = [info["signals"]]
    observations: list[Any] = [observation]
    actions: list[Any] = []
    intents: list[Any] = []
    rewards: list[float] = []
    outcome = "stopped"
    while max_steps is None or len(actions) < max_steps:
        intent = demonstrator.act(observation, info)
        action = demonstrator.to_action(intent)
        observation, reward, terminated, truncated, info = env.step(action)
        intents.append(intent)
        actions.append(action)
        observations.append(observation)
        rewards.append(float(reward))
        samples.append(info["signals"])
        if terminated or truncated:
            outcome = "terminated" if terminated else "truncated"
            break
    signals = {name: np.array([s[name] for s in samples], dtype=np.float64) for name in samples[0]}
    return Rollout(
        label=demonstrator.label,
        signals=signals,
        params=params,
        observations=tuple(observations),
        actions=tuple(actions),
        intents=tuple(intents),
        rewards=np.array(rewards, dtype=np.float64),
        final_info=info,
        outcome=outcome,
    )
