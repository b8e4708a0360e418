"""A scripted car driver: plans a clear path through the workspace and follows it.

The planner searches an occupancy grid (cells of `resolution_m`) in which a
cell is free when it keeps `clearance_m` from every obstacle and `wall_margin_m`
from the workspace border (Dijkstra, 8-connected), then shortcuts the path to
the fewest waypoints whose straight segments keep the same clearance. The
driver steers by pure pursuit (Coulter 1992) towards a look-ahead point on the
path and holds a cruise speed with a proportional pedal controller.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from peg_studio.errors import ConfigError
from peg_studio.worlds.car.env import CarControls, CarEnv

__all__ = ["PurePursuit", "plan_path", "segment_is_clear"]

Point = tuple[float, float]
SAMPLE_SPACING_M = 0.25


def _clear(env: CarEnv, point: Point, clearance_m: float, wall_margin_m: float) -> bool:
    x, y = point
    inside = wall_margin_m <= x <= env.width - wall_margin_m
    inside = inside and wall_margin_m <= y <= env.height - wall_margin_m
    return inside and env.obstacle_distance(x, y) >= clearance_m


def segment_is_clear(
    env: CarEnv, start: Point, end: Point, clearance_m: float, wall_margin_m: float
) -> bool:
    """True when every point of the segment keeps the clearances (sampled every 0.25 m)."""
    samples = max(2, math.ceil(math.dist(start, end) / SAMPLE_SPACING_M) + 1)
    return all(
        _clear(env, (x, y), clearance_m, wall_margin_m)
        for x, y in zip(
            np.linspace(start[0], end[0], samples),
            np.linspace(start[1], end[1], samples),
            strict=True,
        )
    )


def plan_path(
    env: CarEnv,
    start: Point,
    goal: Point,
    *,
    clearance_m: float,
    wall_margin_m: float = 1.5,
    resolution_m: float = 0.5,
) -> list[Point]:
    """Waypoints from `start` to `goal` keeping `clearance_m` from obstacles.

    The start and goal themselves may lie closer (the car begins where it is);
    the path joins the free grid at the free cells nearest to them. Raises
    ConfigError when the layout has no such path.
    """
    ncol, nrow = round(env.width / resolution_m), round(env.height / resolution_m)

    def centre(cell: tuple[int, int]) -> Point:
        return ((cell[0] + 0.5) * resolution_m, (cell[1] + 0.5) * resolution_m)

    free = np.zeros((ncol, nrow), dtype=bool)
    for i in range(ncol):
        for j in range(nrow):
            free[i, j] = _clear(env, centre((i, j)), clearance_m, wall_margin_m)
    cells = np.argwhere(free)
    if not len(cells):
        raise ConfigError(f"layout {env.layout.name!r} has no room for a {clearance_m} m clearance")

    def nearest_free(point: Point) -> tuple[int, int]:
        centres = (cells + 0.5) * resolution_m
        return tuple(cells[int(np.argmin(np.hypot(*(centres - point).T)))])

    source, target = nearest_free(start), nearest_free(goal)
    best = {source: 0.0}
    previous: dict[tuple[int, int], tuple[int, int]] = {}
    queue = [(0.0, source)]
    moves = [(di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]
    while queue:
        cost, cell = heapq.heappop(queue)
        if cell == target:
            break
        if cost > best[cell]:
            continue
        for di, dj in moves:
            nxt = (cell[0] + di, cell[1] + dj)
            if 0 <= nxt[0] < ncol and 0 <= nxt[1] < nrow and free[nxt]:
                new_cost = cost + math.hypot(di, dj)
                if new_cost < best.get(nxt, math.inf):
                    best[nxt], previous[nxt] = new_cost, cell
                    heapq.heappush(queue, (new_cost, nxt))
    if target not in best:
        raise ConfigError(
            f"layout {env.layout.name!r} has no path to the goal keeping {clearance_m} m "
            "from obstacles"
        )
    chain = [target]
    while chain[-1] != source:
        chain.append(previous[chain[-1]])
    points = [start, *(centre(c) for c in reversed(chain)), goal]
    return _shortcut(env, points, clearance_m, wall_margin_m)


def _shortcut(
    env: CarEnv, points: list[Point], clearance_m: float, wall_margin_m: float
) -> list[Point]:
    """Greedy line of sight: from each kept point jump to the farthest one still visible."""
    kept, index = [points[0]], 0
    while index < len(points) - 1:
        far = index + 1
        for candidate in range(len(points) - 1, index + 1, -1):
            ends_are_free = candidate == len(points) - 1 or index == 0
            check = 0.0 if ends_are_free else clearance_m
            if segment_is_clear(env, points[index], points[candidate], check, 0.0) and (
                segment_is_clear(
                    env,
                    _trim(points[index], points[candidate], index == 0),
                    _trim(points[candidate], points[index], candidate == len(points) - 1),
                    clearance_m,
                    wall_margin_m,
                )
            ):
                far = candidate
                break
        kept.append(points[far])
        index = far
    return kept


def _trim(point: Point, towards: Point, is_end: bool, length_m: float = 2.0) -> Point:
    """An endpoint moved `length_m` along the segment when it is the free start or goal."""
    if not is_end:
        return point
    distance = math.dist(point, towards)
    if distance <= 2 * length_m:
        return ((point[0] + towards[0]) / 2, (point[1] + towards[1]) / 2)
    f = length_m / distance
    return (point[0] + f * (towards[0] - point[0]), point[1] + f * (towards[1] - point[1]))


class PurePursuit:
    """Steers towards the point `lookahead_m` ahead on a polyline; holds `cruise_m_s`."""

    def __init__(
        self,
        env: CarEnv,
        waypoints: Sequence[Point],
        *,
        cruise_m_s: float,
        lookahead_m: float = 3.0,
        speed_gain: float = 0.8,
    ) -> None:
        if len(waypoints) < 2:
            raise ConfigError("a path needs at least two waypoints")
        self.env = env
        self.waypoints: NDArray[np.float64] = np.asarray(waypoints, dtype=np.float64)
        self.cruise_m_s = cruise_m_s
        self.lookahead_m = lookahead_m
        self.speed_gain = speed_gain
        self.segment = 0

    def lookahead_point(self, x: float, y: float) -> NDArray[np.float64]:
        """The path point `lookahead_m` beyond the car's projection (never moving backwards)."""
        points, position = self.waypoints, np.array([x, y])
        best, best_distance, best_t = self.segment, math.inf, 0.0
        for index in range(self.segment, len(points) - 1):
            a, b = points[index], points[index + 1]
            span = b - a
            t = float(np.clip(np.dot(position - a, span) / max(np.dot(span, span), 1e-12), 0, 1))
            distance = float(np.linalg.norm(a + t * span - position))
            if distance < best_distance:
                best, best_distance, best_t = index, distance, t
        self.segment = best
        remaining = self.lookahead_m
        a, b = points[best], points[best + 1]
        here: NDArray[np.float64] = a + best_t * (b - a)
        for index in range(best, len(points) - 1):
            end: NDArray[np.float64] = points[index + 1]
            length = float(np.linalg.norm(end - here))
            if length >= remaining:
                return here + (end - here) * (remaining / length)
            remaining -= length
            here = end
        last: NDArray[np.float64] = points[-1]
        return last

    def controls(self, x: float, y: float, theta: float, v: float) -> CarControls:
        config = self.env.config
        tx, ty = self.lookahead_point(x, y)
        alpha = math.atan2(ty - y, tx - x) - theta  # > 0: the point is to the left
        distance = max(math.hypot(tx - x, ty - y), 1e-6)
        psi = -math.atan2(2.0 * config.wheelbase_m * math.sin(alpha), distance)  # + is right
        steering = float(np.clip(psi / config.max_steer_rad, -1.0, 1.0))
        error = self.cruise_m_s - v
        throttle = float(np.clip(self.speed_gain * error, 0.0, 1.0))
        brake = float(np.clip(-self.speed_gain * error, 0.0, 1.0))
        return CarControls(steering, throttle, brake, 1)
