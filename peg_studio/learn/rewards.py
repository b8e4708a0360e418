"""LfD-STL rewards from ranked demonstrations: a ramp along each demonstration.

A demonstration of length L with score r gives its t-th state the reward
`r * (t + 1) / L`, so the reward grows along the demonstration and ends at its
score (docs/method.md §4.1, read from the CoRL 2020 figure). The grid learners use
`ramp_rewards` (one reward per state); the car reuses `ramp` per state sample.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from peg_studio.errors import ConfigError

__all__ = ["AGGREGATES", "ramp", "ramp_rewards"]


def ramp(score: float, length: int) -> NDArray[np.float64]:
    """The ramp `score * (t + 1) / length` for t = 0..length-1.

    Examples
    --------
    >>> ramp(2.0, 4).tolist()
    [0.5, 1.0, 1.5, 2.0]
    """
    if length < 1:
        raise ConfigError(f"a demonstration needs at least one state, got length {length}")
    if not np.isfinite(score):
        raise ConfigError(f"a demonstration score must be finite, got {score}")
    return float(score) * np.arange(1, length + 1, dtype=np.float64) / length


AGGREGATES = ("mean", "max")


def ramp_rewards(
    demo_states: Sequence[Sequence[int] | NDArray[np.integer]],
    scores: Sequence[float],
    n_states: int,
    *,
    aggregate: str = "mean",
) -> NDArray[np.float64]:
    """Per-state rewards: the mean (or max) over demonstrations through a state of their ramp.

    A demonstration that visits a state more than once contributes its ramp at
    the last visit, i.e. how far along the demonstration the state was when it
    was left for good *(ours)*. States no demonstration visits get 0.
    `aggregate="max"` keeps the best demonstration's value instead of the mean
    (the mean, docs/method.md §4.2, lets a weaker demonstration through the goal pull the
    goal's reward below that of the cells before it).

    Parameters
    ----------
    demo_states : sequence of sequences of int
        The visited states of each demonstration, start state first.
    scores : sequence of float
        One score per demonstration (PeGLearn: `Z @ w`).
    n_states : int
    aggregate : {"mean", "max"}

    Returns
    -------
    ndarray, shape (n_states,)

    Examples
    --------
    >>> ramp_rewards([[0, 1, 2], [0, 3]], [0.6, 1.0], 4).round(3).tolist()
    [0.35, 0.4, 0.6, 1.0]
    """
    if len(demo_states) != len(scores):
        raise ConfigError(
            f"got {len(demo_states)} demonstrations but {len(scores)} scores; give one score each"
        )
    if aggregate not in AGGREGATES:
        raise ConfigError(f"unknown aggregate {aggregate!r}; choose mean or max")
    total = np.zeros(n_states)
    best = np.full(n_states, -np.inf)
    count = np.zeros(n_states)
    for index, (demo, score) in enumerate(zip(demo_states, scores, strict=True)):
        states = np.asarray(demo, dtype=np.int64)
        values = ramp(score, len(states))
        if states.min() < 0 or states.max() >= n_states:
            raise ConfigError(
                f"demonstration {index} visits a state outside 0..{n_states - 1} "
                f"({states.min()}..{states.max()}); was it recorded on another map?"
            )
        visited, index_in_reversed = np.unique(states[::-1], return_index=True)
        contribution = values[len(states) - 1 - index_in_reversed]
        total[visited] += contribution
        best[visited] = np.maximum(best[visited], contribution)
        count[visited] += 1
    rewards = np.zeros(n_states)
    if aggregate == "max":
        np.copyto(rewards, best, where=count > 0)
    else:
        np.divide(total, count, out=rewards, where=count > 0)
    return rewards
