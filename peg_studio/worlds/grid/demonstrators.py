"""The grid world's synthetic demonstrators: clickers that pick the neighbouring cell to enter.

- `good` follows a shortest obstacle-free path from wherever it is (so it
  replans after a slip), preferring cells far from obstacles;
- `careful` keeps clear of obstacles the way a person who has seen a slip
  does: a step onto a cell costs it one extra step per obstacle beside that
  cell, so it walks around a gap between two obstacles when the way round is short;
- `noisy` is `good` clicking a random safe neighbour with probability 0.25;
- `bad` walks to the nearest obstacle and steps on it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from peg_studio.errors import ConfigError
from peg_studio.worlds.grid.env import GridWorldEnv
from peg_studio.worlds.grid.maps import Cell, bfs_distances, hole_weighted_costs, neighbours

__all__ = ["GridClicker", "make_demonstrator"]

NOISY_CLICK_PROB = 0.25
CAREFUL_HOLE_COST = 1.0
"""Extra steps the `careful` clicker pays per obstacle beside a cell it enters."""


def make_demonstrator(
    name: str, env: Any, seed: int, *, random_click_prob: float | None = None
) -> GridClicker:
    """The clicker `name` for a grid env (wrapped or not).

    `random_click_prob` overrides the probability of clicking a random safe
    neighbour instead of following the path.
    """
    prob = NOISY_CLICK_PROB if name == "noisy" else 0.0
    if random_click_prob is not None:
        prob = random_click_prob
    if not 0.0 <= prob <= 1.0:
        raise ConfigError(f"random_click_prob must be in [0, 1], got {prob}")
    return GridClicker(
        env.unwrapped,
        np.random.default_rng(seed),
        target="obstacle" if name == "bad" else "goal",
        random_click_prob=prob,
        label=name,
        hole_cost=CAREFUL_HOLE_COST if name == "careful" else 0.0,
    )


class GridClicker:
    """Clicks, from its current cell, the neighbour one step closer to its target.

    The target is the goal (`good`, `careful`, `noisy`) or the nearest
    obstacle (`bad`). Distances are path costs through obstacle-free cells
    (`hole_weighted_costs`; with `hole_cost=0` the step counts of breadth-first
    search), so the path is a cheapest safe one from wherever a slip left the
    agent; among equally cheap moves it prefers the cell farthest from
    obstacles, then a random one. With probability `random_click_prob` it
    clicks a uniformly random non-obstacle neighbour instead.
    """

    def __init__(
        self,
        env: GridWorldEnv,
        rng: np.random.Generator,
        *,
        target: str,
        random_click_prob: float,
        label: str,
        hole_cost: float = 0.0,
    ) -> None:
        self.env = env
        self.rng = rng
        self.random_click_prob = random_click_prob
        self.label = f"synthetic:{label}"
        self._distance: NDArray[np.float64] | NDArray[np.int64]
        if target == "goal":
            goal = env.state_to_cell(env.goal_state)
            self._distance = hole_weighted_costs(env.desc, goal, hole_cost)
            return
        cells = [env.state_to_cell(s) for s in sorted(env.obstacle_states)]
        if not cells:
            raise ConfigError("the bad grid demonstrator needs a map with at least one obstacle")
        self._distance = bfs_distances(env.desc, cells)

    def reset(self, observation: Any, info: Mapping[str, Any]) -> None:
        """Nothing to forget: the clicker plans from the current cell at every step."""

    def act(self, observation: Any, info: Mapping[str, Any]) -> Cell:
        env = self.env
        cell = env.state_to_cell(int(observation))
        around = neighbours(cell, env.nrow, env.ncol)
        safe = [c for c in around if env.desc[c[0]][c[1]] != "H"]
        if self.random_click_prob > 0 and self.rng.random() < self.random_click_prob and safe:
            return safe[int(self.rng.integers(len(safe)))]
        reachable = [c for c in around if self._distance[c] >= 0]
        if not reachable:
            raise ConfigError(f"the grid demonstrator is stuck at {cell}: no neighbour leads on")
        nearest = min(self._distance[c] for c in reachable)
        closer = [c for c in reachable if self._distance[c] == nearest]
        clearance = [env.signals_at(env.cell_to_state(*c))["d_obs"] for c in closer]
        best = [c for c, d in zip(closer, clearance, strict=True) if d == max(clearance)]
        return best[int(self.rng.integers(len(best)))]

    def to_action(self, intent: Cell) -> int:
        """The move towards the clicked cell; ConfigError when it is not a neighbour."""
        action = self.env.action_towards(intent)
        if action is None:
            cell = self.env.state_to_cell(self.env.state)
            raise ConfigError(f"clicked cell {tuple(intent)} is not a neighbour of {cell}")
        return action

    def raw(self, intent: Cell) -> dict[str, Any]:
        return {"clicked_cell": [int(intent[0]), int(intent[1])]}
