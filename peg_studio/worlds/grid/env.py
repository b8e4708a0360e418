"""A slippery FrozenLake-like grid world in which a person demonstrates by clicking cells.

Id `peg_studio/GridWorld-v0` (docs/method.md §7.1). Actions follow FrozenLake:
0 left, 1 down, 2 right, 3 up. With probability `slip` a move goes to a
uniformly random one of the four neighbours instead (possibly the intended
one); a move off the grid stays put; obstacles (H) and the goal (G) end the
episode. The reward is FrozenLake's: 1 on reaching the goal, 0 otherwise.

World coordinates for drawing: cell (row, col) covers x in [col, col + 1] and
y in [row, row + 1]; y grows downward, like the screen.

Signals (`info["signals"]`, at reset and after every step):
- `d_obs`: Manhattan distance from the agent's cell to the nearest obstacle
  (0 on an obstacle; `nrow + ncol` on a map with no obstacles, larger than any
  distance inside the grid);
- `d_goal`: Manhattan distance to the goal cell;
- `t`: steps taken in the episode; `x`: column; `y`: row.
Params (`info["params"]`, at reset): `T_goal`, the length of the shortest
obstacle-free path from start to goal (breadth-first search). `info["cell"]`
is the agent's (row, col); after a step `info["slipped"]` says whether the
move went elsewhere than intended (a person is never shown it).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from peg_studio.errors import ConfigError
from peg_studio.sim.canvas import Canvas
from peg_studio.sim.config import config_from_mapping
from peg_studio.sim.render import CanvasRendering, render_metadata
from peg_studio.sim.signals import Signal
from peg_studio.worlds.grid.maps import (
    MOVES,
    Cell,
    find_cells,
    generate_map,
    shortest_path_length,
    validate_desc,
)

__all__ = ["GridConfig", "GridWorldEnv", "Transition"]

Transition = tuple[float, int, float, bool]
SIGNALS = {
    "d_obs": Signal("cells", "integer"),
    "d_goal": Signal("cells", "integer"),
    "t": Signal("steps", "integer"),
    "x": Signal("cells", "integer"),
    "y": Signal("cells", "integer"),
}
PARAMS = ("T_goal",)


MAX_GRID_SIDE = 64
"""Rows or columns of a grid at most: the env's exact transition table and obstacle distances
grow with the cells times the obstacles (a 150x150 grid took 1.8 GB just to be checked)."""


@dataclass(frozen=True)
class GridConfig:
    """Grid-world settings; a task file's `env_config` table holds these keys."""

    desc: tuple[str, ...] | None = None
    """The map as FrozenLake row strings (S, F, H, G); None generates one from the fields below."""
    nrow: int = 8
    """Rows of a generated map."""
    ncol: int = 8
    """Columns of a generated map."""
    obstacle_density: float = 0.15
    """Fraction of the cells other than S and G that are obstacles in a generated map, in [0, 1)."""
    map_seed: int = 0
    """Seed of a generated map: the map belongs to the task, not to the episode seed."""
    slip: float = 0.2
    """Probability in [0, 1) that a move goes to a uniformly random neighbour instead."""
    max_steps: int = 100
    """Steps after which an episode is truncated."""

    def validate(self, prefix: str = "") -> None:
        """Range checks that the types alone do not express."""
        if not 0.0 <= self.slip < 1.0:
            raise ConfigError(f"{prefix}slip must be in [0, 1), got {self.slip}")
        if self.max_steps < 1:
            raise ConfigError(f"{prefix}max_steps must be at least 1, got {self.max_steps}")
        if self.desc is None and (self.nrow < 1 or self.ncol < 1):
            raise ConfigError(
                f"{prefix}nrow and ncol must be positive, got {self.nrow}x{self.ncol}"
            )
        rows, cols = (
            (len(self.desc), max(map(len, self.desc), default=0))
            if self.desc
            else (
                self.nrow,
                self.ncol,
            )
        )
        if rows > MAX_GRID_SIDE or cols > MAX_GRID_SIDE:
            raise ConfigError(
                f"{prefix}a {rows}x{cols} grid is larger than {MAX_GRID_SIDE}x{MAX_GRID_SIDE}, "
                "the largest the exact planner and the learners handle in memory"
            )


class GridWorldEnv(CanvasRendering, gym.Env):
    """The slippery grid world; keyword arguments are GridConfig fields (see the module doc)."""

    # gymnasium declares `metadata` on instances, but reads and documents it as a class attribute
    metadata: ClassVar[dict[str, Any]] = render_metadata(fps=4)  # type: ignore[misc]
    CONFIG = GridConfig
    world_y_up = False
    """Drawing: y grows downward (row index), like the screen."""
    SIGNALS = SIGNALS
    PARAMS = PARAMS

    def __init__(self, render_mode: str | None = None, **config: Any) -> None:
        self.set_render_mode(render_mode)
        self.config = config_from_mapping(GridConfig, config, "GridWorld config")
        if self.config.desc is not None:
            self.desc = validate_desc(self.config.desc)
        else:
            self.desc = generate_map(
                self.config.nrow,
                self.config.ncol,
                self.config.obstacle_density,
                np.random.default_rng(self.config.map_seed),
            )
        self.nrow, self.ncol = len(self.desc), len(self.desc[0])
        self.n_states = self.nrow * self.ncol
        self.n_actions = len(MOVES)
        self.slip = self.config.slip
        self.max_steps = self.config.max_steps
        self.start_state = self.cell_to_state(*find_cells(self.desc, "S")[0])
        self.goal_state = self.cell_to_state(*find_cells(self.desc, "G")[0])
        self.obstacle_states = frozenset(self.cell_to_state(*c) for c in find_cells(self.desc, "H"))
        self._d_obs = self._obstacle_distances()
        goal_cell = self.state_to_cell(self.goal_state)
        self._d_goal = np.array(
            [
                abs(r - goal_cell[0]) + abs(c - goal_cell[1])
                for r, c in map(self.state_to_cell, range(self.n_states))
            ],
            dtype=np.float64,
        )
        self.shortest_path_length = shortest_path_length(self.desc)
        self.P = self._transition_table()
        self.observation_space = spaces.Discrete(self.n_states)
        self.action_space = spaces.Discrete(self.n_actions)
        self.state = self.start_state
        self.t = 0
        self.trail: list[int] = [self.start_state]

    # --- geometry ---------------------------------------------------------------------------

    def state_to_cell(self, state: int) -> Cell:
        """(row, col) of a state index (row-major, like FrozenLake)."""
        return divmod(int(state), self.ncol)

    def cell_to_state(self, row: int, col: int) -> int:
        return int(row) * self.ncol + int(col)

    def is_terminal(self, state: int) -> bool:
        return state == self.goal_state or state in self.obstacle_states

    def _move(self, state: int, action: int) -> int:
        row, col = self.state_to_cell(state)
        dr, dc = MOVES[action]
        nrow, ncol = row + dr, col + dc
        if 0 <= nrow < self.nrow and 0 <= ncol < self.ncol:
            return self.cell_to_state(nrow, ncol)
        return state

    def action_towards(self, cell: Cell) -> int | None:
        """The action whose intended move goes from the agent's cell to the clicked `cell`.

        None when `cell` is not one of its four neighbours (a click elsewhere is ignored).
        """
        row, col = self.state_to_cell(self.state)
        offset = (int(cell[0]) - row, int(cell[1]) - col)
        return MOVES.index(offset) if offset in MOVES else None

    def _obstacle_distances(self) -> NDArray[np.float64]:
        obstacles = [self.state_to_cell(s) for s in sorted(self.obstacle_states)]
        if not obstacles:
            return np.full(self.n_states, float(self.nrow + self.ncol))
        rows, cols = np.divmod(np.arange(self.n_states), self.ncol)
        obs = np.array(obstacles)
        dist = np.abs(rows[:, None] - obs[None, :, 0]) + np.abs(cols[:, None] - obs[None, :, 1])
        nearest: NDArray[np.float64] = dist.min(axis=1).astype(np.float64)
        return nearest

    def _transition_table(self) -> dict[int, dict[int, list[Transition]]]:
        """Exact P[s][a]: the intended move with 1 - slip, each neighbour with slip / 4, merged."""
        table: dict[int, dict[int, list[Transition]]] = {}
        for state in range(self.n_states):
            table[state] = {}
            for action in range(self.n_actions):
                if self.is_terminal(state):
                    table[state][action] = [(1.0, state, 0.0, True)]
                    continue
                probs: dict[int, float] = {}
                for direction in range(self.n_actions):
                    weight = self.slip / self.n_actions + (
                        1.0 - self.slip if direction == action else 0.0
                    )
                    nxt = self._move(state, direction)
                    probs[nxt] = probs.get(nxt, 0.0) + weight
                table[state][action] = [
                    (p, nxt, self._reward(nxt), self.is_terminal(nxt))
                    for nxt, p in sorted(probs.items())
                    if p > 0.0
                ]
        return table

    def _reward(self, state: int) -> float:
        return 1.0 if state == self.goal_state else 0.0

    # --- gymnasium API ----------------------------------------------------------------------

    def signals(self) -> dict[str, float]:
        """The STL signals of the current state (see the module doc)."""
        return self.signals_at(self.state, self.t)

    def signals_at(self, state: int, t: int = 0) -> dict[str, float]:
        """The STL signals the agent would report in `state` at step `t`."""
        row, col = self.state_to_cell(state)
        return {
            "d_obs": float(self._d_obs[state]),
            "d_goal": float(self._d_goal[state]),
            "t": float(t),
            "x": float(col),
            "y": float(row),
        }

    def params(self) -> dict[str, float]:
        return {"T_goal": float(self.shortest_path_length)}

    @classmethod
    def params_of_map(cls, config: Mapping[str, Any], recorded_map: Any) -> dict[str, float]:
        """The params of an episode played on `recorded_map` (a session header's `map`),
        recomputed from the map: a header's own params are not trusted to score it."""
        return {"T_goal": float(shortest_path_length(validate_desc(recorded_map)))}

    def _info(self) -> dict[str, Any]:
        return {"signals": self.signals(), "cell": self.state_to_cell(self.state)}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[int, dict[str, Any]]:
        super().reset(seed=seed)
        self.state = self.start_state
        self.t = 0
        self.trail = [self.state]
        info = self._info()
        info["params"] = self.params()
        self.show_frame()
        return self.state, info

    def step(self, action: Any) -> tuple[int, float, bool, bool, dict[str, Any]]:
        if not self.action_space.contains(action):
            raise ConfigError(
                f"GridWorld action must be an integer 0..3 (left, down, right, up), got {action!r}"
            )
        if self.np_random.random() < self.slip:
            direction = int(self.np_random.integers(self.n_actions))
        else:
            direction = int(action)
        absorbed = self.is_terminal(self.state)  # obstacles and the goal absorb, as in P
        if not absorbed:
            self.state = self._move(self.state, direction)
        self.t += 1
        self.trail.append(self.state)
        terminated = self.is_terminal(self.state)
        truncated = not terminated and self.t >= self.max_steps
        info = self._info()
        info["slipped"] = direction != int(action)
        reward = 0.0 if absorbed else self._reward(self.state)
        self.show_frame()
        return self.state, reward, terminated, truncated, info

    @staticmethod
    def get_keys_to_action() -> dict[str, int]:
        """W, A, S, D as the four moves, for `gymnasium.utils.play.play` (turn-based: pass
        `wait_on_player=True`)."""
        return {"a": 0, "s": 1, "d": 2, "w": 3}

    # --- drawing ----------------------------------------------------------------------------

    @property
    def world_bounds(self) -> tuple[float, float, float, float]:
        return (0.0, 0.0, float(self.ncol), float(self.nrow))

    def draw(self, canvas: Canvas) -> None:
        """Cells, the agent's trail in this episode, and the agent."""
        roles = {"F": "free", "H": "obstacle", "S": "start", "G": "goal"}
        for row, letters in enumerate(self.desc):
            for col, letter in enumerate(letters):
                canvas.rect(col, row, 1.0, 1.0, roles[letter])
                canvas.rect(col, row, 1.0, 1.0, "grid", outline=True)
        if len(self.trail) > 1:
            points = [(c + 0.5, r + 0.5) for r, c in map(self.state_to_cell, self.trail)]
            canvas.line(points, "trail", width=0.1)
        row, col = self.state_to_cell(self.state)
        canvas.circle(col + 0.5, row + 0.5, 0.35, "agent")

    def draw_limit(
        self, canvas: Canvas, signal: str, level: float, *, keep_above: bool
    ) -> str | None:
        """Draw the cells where `signal` breaks a bound (below `level` when `keep_above`),
        role "limit", and say what they are; `d_obs` >= 1 marks the obstacle cells.
        None (nothing drawn) for another signal or bound, or when no cell breaks it."""
        if signal != "d_obs" or not keep_above:
            return None
        cells = [self.state_to_cell(s) for s in range(self.n_states) if self._d_obs[s] < level]
        for row, col in cells:
            canvas.rect(col, row, 1.0, 1.0, "limit")
            canvas.rect(col, row, 1.0, 1.0, "limit", outline=True)
        if not cells:
            return None
        if level <= 1:
            return "the obstacle cells (holes)"
        return f"cells nearer than {level:g} steps to an obstacle"
