"""Grid-world maps as FrozenLake `desc` strings: validation, random generation, path lengths.

A map is a tuple of equal-length strings over S (start), G (goal), H (obstacle,
a "hole") and F (free). Generated maps put S in the top-left and G in the
bottom-right corner, like FrozenLake's `generate_random_map`, and always have
a start-to-goal path that avoids every obstacle.
"""

from __future__ import annotations

import heapq
from collections import deque
from collections.abc import Iterable, Sequence
from typing import cast

import numpy as np
from numpy.typing import NDArray

from peg_studio.errors import ConfigError

__all__ = [
    "MAX_GENERATION_ATTEMPTS",
    "Cell",
    "bfs_distances",
    "find_cells",
    "generate_map",
    "hole_weighted_costs",
    "neighbours",
    "validate_desc",
]

Cell = tuple[int, int]
MAX_GENERATION_ATTEMPTS = 1000
MAP_LETTERS = frozenset("SFHG")
# Row and column offsets of the four moves, indexed by FrozenLake action: left, down, right, up.
MOVES: tuple[Cell, ...] = ((0, -1), (1, 0), (0, 1), (-1, 0))


def validate_desc(desc: Iterable[str]) -> tuple[str, ...]:
    """Check a map's shape and letters; return it as a tuple of strings.

    Raises ConfigError for ragged rows, unknown letters, not exactly one S and
    one G, or no obstacle-free path from S to G.
    """
    if isinstance(desc, str):
        raise ConfigError("a grid map is a list of row strings, e.g. ['SFF', 'FHF', 'FFG']")
    rows = tuple(str(row) for row in desc)
    if not rows or not rows[0]:
        raise ConfigError("a grid map needs at least one row and one column")
    if any(len(row) != len(rows[0]) for row in rows):
        raise ConfigError(f"grid map rows have different lengths: {[len(r) for r in rows]}")
    bad = sorted(set("".join(rows)) - MAP_LETTERS)
    if bad:
        raise ConfigError(f"grid map has unknown letters {bad}; use S, F, H, G")
    for letter, what in (("S", "start"), ("G", "goal")):
        count = "".join(rows).count(letter)
        if count != 1:
            raise ConfigError(f"grid map needs exactly one {what} {letter!r}, found {count}")
    start, goal = find_cells(rows, "S")[0], find_cells(rows, "G")[0]
    if bfs_distances(rows, goal)[start] < 0:
        raise ConfigError("grid map has no obstacle-free path from S to G")
    return rows


def shortest_path_length(desc: Sequence[str]) -> int:
    """Steps of the shortest obstacle-free path from S to G of a valid map (the param T_goal)."""
    return int(bfs_distances(desc, find_cells(desc, "S")[0])[find_cells(desc, "G")[0]])


def find_cells(desc: Sequence[str], letter: str) -> list[Cell]:
    """All (row, col) cells holding `letter`, in row-major order."""
    return [(r, c) for r, row in enumerate(desc) for c, ch in enumerate(row) if ch == letter]


def neighbours(cell: Cell, nrow: int, ncol: int) -> list[Cell]:
    """The in-grid 4-neighbours of `cell`."""
    row, col = cell
    return [
        (row + dr, col + dc) for dr, dc in MOVES if 0 <= row + dr < nrow and 0 <= col + dc < ncol
    ]


def bfs_distances(desc: Sequence[str], sources: Cell | Iterable[Cell]) -> NDArray[np.int64]:
    """Steps from the nearest of `sources` to every cell through non-obstacle cells; -1 if none.

    `sources` is one (row, col) cell or several; a source may itself be an
    obstacle (to measure the way to the nearest obstacle), but the path never
    passes through one. O(rows * cols).
    """
    nrow, ncol = len(desc), len(desc[0])
    one = isinstance(sources, tuple) and isinstance(sources[0], int)
    cells = cast("Iterable[Cell]", [sources] if one else sources)
    dist = np.full((nrow, ncol), -1, dtype=np.int64)
    queue: deque[Cell] = deque()
    for cell in cells:
        cell = (int(cell[0]), int(cell[1]))
        if dist[cell] < 0:
            dist[cell] = 0
            queue.append(cell)
    while queue:
        cell = queue.popleft()
        for nxt in neighbours(cell, nrow, ncol):
            if dist[nxt] < 0 and desc[nxt[0]][nxt[1]] != "H":
                dist[nxt] = dist[cell] + 1
                queue.append(nxt)
    return dist


def hole_weighted_costs(desc: Sequence[str], target: Cell, hole_cost: float) -> NDArray[np.float64]:
    """Cheapest way to `target`; entering a cell costs 1 + `hole_cost` per hole beside it.

    A path past a hole risks a slip into it, so a careful walker pays for
    each hole next to a cell it steps on; `hole_cost=0` gives the BFS step
    counts. Paths never pass through a hole; -1 where `target` is unreachable.
    Dijkstra, O(cells log cells).
    """
    nrow, ncol = len(desc), len(desc[0])
    holes_beside = np.zeros((nrow, ncol))
    for row in range(nrow):
        for col in range(ncol):
            holes_beside[row, col] = sum(
                desc[r][c] == "H" for r, c in neighbours((row, col), nrow, ncol)
            )
    cost = np.full((nrow, ncol), np.inf)
    cost[target] = 0.0
    frontier: list[tuple[float, Cell]] = [(0.0, target)]
    while frontier:
        here_cost, cell = heapq.heappop(frontier)
        if here_cost > cost[cell]:
            continue
        step = 1.0 + hole_cost * holes_beside[cell]  # what entering `cell` costs
        for previous in neighbours(cell, nrow, ncol):
            if desc[previous[0]][previous[1]] != "H" and here_cost + step < cost[previous]:
                cost[previous] = here_cost + step
                heapq.heappush(frontier, (here_cost + step, previous))
    cost[np.isinf(cost)] = -1.0
    return cost


def generate_map(
    nrow: int, ncol: int, obstacle_density: float, rng: np.random.Generator
) -> tuple[str, ...]:
    """A random map with round(density * (cells - 2)) obstacles and a safe S-to-G path.

    Obstacles are placed uniformly at random among the cells other than the
    corners S (0, 0) and G (nrow-1, ncol-1); a placement without a safe path is
    redrawn, at most MAX_GENERATION_ATTEMPTS times. Raises ConfigError when the
    density leaves fewer free cells than any path needs, or when no attempt
    succeeds.
    """
    if nrow < 1 or ncol < 1 or nrow * ncol < 2:
        raise ConfigError(f"grid size {nrow}x{ncol} is too small; it needs at least 2 cells")
    if not 0.0 <= obstacle_density < 1.0:
        raise ConfigError(f"obstacle_density must be in [0, 1), got {obstacle_density}")
    inner = nrow * ncol - 2
    n_obstacles = round(obstacle_density * inner)
    shortest_possible = nrow + ncol - 3  # cells strictly between S and G on a monotone path
    if inner - n_obstacles < shortest_possible:
        raise ConfigError(
            f"obstacle_density {obstacle_density} puts {n_obstacles} obstacles on a {nrow}x{ncol} "
            f"grid, leaving fewer free cells than a start-to-goal path needs "
            f"({shortest_possible}); lower the density"
        )
    for _ in range(MAX_GENERATION_ATTEMPTS):
        letters = np.array(["F"] * inner)
        letters[rng.choice(inner, size=n_obstacles, replace=False)] = "H"
        flat = ["S", *letters.tolist(), "G"]
        rows = tuple("".join(flat[r * ncol : (r + 1) * ncol]) for r in range(nrow))
        if bfs_distances(rows, (nrow - 1, ncol - 1))[0, 0] >= 0:
            return rows
    raise ConfigError(
        f"no {nrow}x{ncol} map with obstacle_density {obstacle_density} and a safe start-to-goal "
        f"path was found in {MAX_GENERATION_ATTEMPTS} attempts; lower the density"
    )
