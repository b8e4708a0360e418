"""How far the goal is along a path that keeps clear of the obstacles, over the whole workspace.

The expert reward pays progress in this distance rather than in the straight
line to the goal: behind an obstacle the straight line runs through it, and a
policy paid for straight-line progress parks in front of the obstacle, where
every way round first takes it farther from the goal (docs/results/car.md).
The distance is Dijkstra's over an 8-connected grid of the workspace, each
move costing its length times `band_cost` where it passes within `clearance`
of an obstacle (so the path bends round the obstacle's band, yet a car inside
the band still has a finite distance and a way out), read off by bilinear
interpolation.
"""

from __future__ import annotations

import heapq
import math
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from peg_studio.errors import ConfigError
from peg_studio.worlds.car.batch import obstacle_distances
from peg_studio.worlds.car.layouts import CarLayout, get_layout

__all__ = ["GoalPathDistance", "goal_path_distance"]

Floats = NDArray[np.float64]
_MOVES = [(dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1) if (dx, dy) != (0, 0)]


class GoalPathDistance:
    """Path distance (m) from points of `layout`'s workspace to its goal (see the module doc)."""

    def __init__(
        self, layout: CarLayout, *, clearance: float, cell: float = 0.25, band_cost: float = 5.0
    ) -> None:
        if cell <= 0 or band_cost < 1 or clearance < 0:
            raise ConfigError(
                f"need cell > 0, band_cost >= 1 and clearance >= 0, got {cell}, {band_cost}, "
                f"{clearance}"
            )
        self.cell = cell
        self.columns = math.ceil(layout.width / cell) + 1
        self.rows = math.ceil(layout.height / cell) + 1
        xs = np.arange(self.columns) * cell
        ys = np.arange(self.rows) * cell
        grid_x, grid_y = np.meshgrid(xs, ys, indexing="ij")
        slow = obstacle_distances(layout, grid_x, grid_y) < clearance
        self.field = _dijkstra(
            np.where(slow, band_cost, 1.0), (layout.goal[0] / cell, layout.goal[1] / cell)
        )
        self.field *= cell

    def __call__(self, x: Floats, y: Floats) -> Floats:
        """The distance at each (x, y), bilinear between grid points; clamped to the grid."""
        gx = np.clip(np.asarray(x, dtype=float) / self.cell, 0.0, self.columns - 1.000001)
        gy = np.clip(np.asarray(y, dtype=float) / self.cell, 0.0, self.rows - 1.000001)
        i, j = gx.astype(np.int64), gy.astype(np.int64)
        fx, fy = gx - i, gy - j
        f = self.field
        value: Floats = (
            f[i, j] * (1 - fx) * (1 - fy)
            + f[i + 1, j] * fx * (1 - fy)
            + f[i, j + 1] * (1 - fx) * fy
            + f[i + 1, j + 1] * fx * fy
        )
        return value


@lru_cache(maxsize=8)
def goal_path_distance(layout_name: str, clearance: float) -> GoalPathDistance:
    """The (cached) path distance of a named layout: every env of a training shares one."""
    return GoalPathDistance(get_layout(layout_name), clearance=clearance)


def _dijkstra(cost: Floats, goal: tuple[float, float]) -> Floats:
    """Shortest-path length (in cells) from every grid point to `goal` (fractional grid
    coordinates), a move between neighbours costing its length times the mean of their costs."""
    columns, rows = cost.shape
    distance = np.full((columns, rows), np.inf)
    queue: list[tuple[float, int, int]] = []
    gx, gy = goal
    for i in (math.floor(gx), math.floor(gx) + 1):
        for j in (math.floor(gy), math.floor(gy) + 1):
            if 0 <= i < columns and 0 <= j < rows:
                start = math.hypot(i - gx, j - gy) * float(cost[i, j])
                if start < distance[i, j]:
                    distance[i, j] = start
                    heapq.heappush(queue, (start, i, j))
    costs = cost.tolist()
    lengths = [math.hypot(dx, dy) for dx, dy in _MOVES]
    done = np.zeros((columns, rows), dtype=bool)
    while queue:
        d, i, j = heapq.heappop(queue)
        if done[i, j]:
            continue
        done[i, j] = True
        here = costs[i][j]
        for (dx, dy), length in zip(_MOVES, lengths, strict=True):
            a, b = i + dx, j + dy
            if 0 <= a < columns and 0 <= b < rows and not done[a, b]:
                candidate = d + length * 0.5 * (here + costs[a][b])
                if candidate < distance[a, b]:
                    distance[a, b] = candidate
                    heapq.heappush(queue, (candidate, a, b))
    return distance
