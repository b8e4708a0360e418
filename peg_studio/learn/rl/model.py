"""A tabular MDP read from a grid env's `P` table: the one model every grid learner shares.

Learners sample from it (Double-Q), plan on it (value iteration, the optimum)
or differentiate through it (MaxEnt / MCE IRL); none of them needs a live env.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol, cast

import numpy as np
from numpy.typing import NDArray

from peg_studio.errors import ConfigError

__all__ = ["TabularModel"]

Outcome = tuple[float, int, float, bool]
"""(probability, next state, reward, done), as FrozenLake's `P[s][a]` lists them."""
Transitions = Mapping[int, Mapping[int, Sequence[Outcome]]] | Sequence[Sequence[Sequence[Outcome]]]


class TabularEnv(Protocol):
    """What `TabularModel.from_env` reads from a grid env (unwrapped)."""

    P: Transitions
    start_state: int
    goal_state: int
    obstacle_states: Iterable[int]


@dataclass(frozen=True, eq=False)
class TabularModel:
    """A finite MDP with a start, a goal and obstacles (hard-spec violations).

    Attributes
    ----------
    transitions : ndarray, shape (n_states, n_actions, n_states)
        `transitions[s, a, s2]` is the probability of moving from s to s2 under a.
    start_state, goal_state : int
    obstacle_states : frozenset of int
        Entering one violates the hard spec and ends the episode.
    """

    transitions: NDArray[np.float64]
    start_state: int
    goal_state: int
    obstacle_states: frozenset[int]

    def __post_init__(self) -> None:
        t = self.transitions
        if t.ndim != 3 or t.shape[0] != t.shape[2] or t.shape[0] == 0:
            raise ConfigError(
                f"transitions must have shape (n_states, n_actions, n_states), got {t.shape}"
            )
        sums = t.sum(axis=2)
        if not np.allclose(sums, 1.0, atol=1e-6):
            s, a = np.argwhere(~np.isclose(sums, 1.0, atol=1e-6))[0]
            raise ConfigError(
                f"transition probabilities of state {s}, action {a} sum to {sums[s, a]:.6g}, "
                "expected 1"
            )
        for name, state in (("start_state", self.start_state), ("goal_state", self.goal_state)):
            if not 0 <= state < t.shape[0]:
                raise ConfigError(f"{name} {state} is outside 0..{t.shape[0] - 1}")
        bad = [s for s in self.obstacle_states if not 0 <= s < t.shape[0]]
        if bad:
            raise ConfigError(f"obstacle states {sorted(bad)} are outside 0..{t.shape[0] - 1}")
        if self.goal_state in self.obstacle_states:
            raise ConfigError(f"goal state {self.goal_state} is also an obstacle")

    @classmethod
    def from_transitions(
        cls,
        P: Transitions,
        *,
        start_state: int,
        goal_state: int,
        obstacle_states: Iterable[int],
        n_actions: int | None = None,
    ) -> TabularModel:
        """Build from a FrozenLake-style `P[s][a] -> [(prob, next, reward, done), ...]`."""
        n_states = len(P)
        if n_states == 0:
            raise ConfigError("the transition table P is empty")
        n_actions = n_actions if n_actions is not None else len(P[0])
        t = np.zeros((n_states, n_actions, n_states))
        for s in range(n_states):
            for a in range(n_actions):
                for prob, nxt, *_ in P[s][a]:
                    t[s, a, int(nxt)] += prob
        return cls(
            transitions=t,
            start_state=int(start_state),
            goal_state=int(goal_state),
            obstacle_states=frozenset(int(s) for s in obstacle_states),
        )

    @classmethod
    def from_env(cls, env: object) -> TabularModel:
        """Read the true model of a grid env (`peg_studio/GridWorld-v0` or any FrozenLake-like)."""
        grid = cast(TabularEnv, getattr(env, "unwrapped", env))
        missing = [
            name
            for name in ("P", "start_state", "goal_state", "obstacle_states")
            if not hasattr(grid, name)
        ]
        if missing:
            raise ConfigError(
                f"{type(grid).__name__} is not a tabular grid env: it has no {', '.join(missing)}"
            )
        return cls.from_transitions(
            grid.P,
            start_state=grid.start_state,
            goal_state=grid.goal_state,
            obstacle_states=grid.obstacle_states,
            n_actions=getattr(getattr(grid, "action_space", None), "n", None),
        )

    @property
    def n_states(self) -> int:
        return int(self.transitions.shape[0])

    @property
    def n_actions(self) -> int:
        return int(self.transitions.shape[1])

    @property
    def terminal(self) -> NDArray[np.bool_]:
        """Boolean mask of the states that end an episode: the goal and every obstacle."""
        mask = np.zeros(self.n_states, dtype=bool)
        mask[self.goal_state] = True
        mask[list(self.obstacle_states)] = True
        return mask

    def outcomes(self) -> list[list[tuple[tuple[int, ...], tuple[float, ...]]]]:
        """Per (state, action): the reachable next states and their cumulative probabilities.

        Sampling with these in plain Python is an order of magnitude faster than
        numpy calls on four-element arrays, which is what a tabular learner does
        at every step.
        """
        table = []
        for s in range(self.n_states):
            row = []
            for a in range(self.n_actions):
                nxt = np.flatnonzero(self.transitions[s, a] > 0)
                cum = np.cumsum(self.transitions[s, a, nxt])
                cum[-1] = 1.0
                row.append((tuple(int(x) for x in nxt), tuple(float(c) for c in cum)))
            table.append(row)
        return table
