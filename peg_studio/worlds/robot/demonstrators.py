"""The mobile robot's synthetic demonstrators: drivers that answer with `CarControls`
(the controls a person's keyboard, wheel or gamepad gives), planned per episode.

- `good` follows the shortest path keeping `PLANNED_CLEARANCE_M` from obstacles and walls
  (a visibility graph over the obstacles' grown corners, searched with networkx), at a
  speed drawn per episode, with smooth steering noise;
- `noisy` likewise, faster and with more noise and jittered waypoints;
- `bad` clips an obstacle: it detours to `CLIP_M` from the obstacle nearest to its
  straight line to the goal (inside the task's clearance, short of touching it), then
  goes on to the goal;
- `bad-wander` wanders off, heading away from the goal with a drifting heading, until
  it hits something or the episode ends.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import networkx as nx
import numpy as np

from peg_studio.errors import ConfigError
from peg_studio.worlds.car.env import CarControls
from peg_studio.worlds.car.layouts import BoxObstacle, Obstacle
from peg_studio.worlds.robot.env import RobotEnv

__all__ = ["ROBOT_STYLES", "RobotDriver", "RobotStyle", "make_demonstrator", "plan_path"]

Point = tuple[float, float]
PLANNED_CLEARANCE_M = 1.0
"""The good drivers' clearance from obstacles and walls: the task's 0.7 m and a margin."""
CLIP_M = 0.5
"""How close `bad` passes an obstacle's surface (m): inside 0.7 m, outside the 0.4 m body."""
SAMPLE_SPACING_M = 0.1
CORNER_GROWTH = 1.1
"""Visibility-graph corners sit this factor beyond the clearance, so edges along a side clear it."""
CYLINDER_CORNERS = 8
NOISE_MEMORY = 0.8


@dataclass(frozen=True)
class RobotStyle:
    """How a scripted robot driver behaves; speeds are fractions of the top linear speed."""

    target: str = "goal"
    """"goal" (plan to it), "clip" (via a point CLIP_M from an obstacle) or "wander"."""
    speed: tuple[float, float] = (0.6, 0.8)
    """Range of the per-episode cruise speed."""
    steering_noise: float = 0.03
    """Standard deviation of the per-step innovation of the steering noise."""
    waypoint_jitter_m: float = 0.0
    waypoint_reached_m: float = 0.4
    """The driver heads for the next waypoint once this close to the current one (m)."""


ROBOT_STYLES: Mapping[str, RobotStyle] = {  # one per name in the robot WORLD's demonstrators
    "good": RobotStyle(),
    "noisy": RobotStyle(speed=(0.6, 1.0), steering_noise=0.12, waypoint_jitter_m=0.15),
    "bad": RobotStyle(target="clip", waypoint_reached_m=0.1),
    "bad-wander": RobotStyle(target="wander", speed=(0.8, 1.0), steering_noise=0.2),
}


def make_demonstrator(name: str, env: Any, seed: int) -> RobotDriver:
    """The driver `name` for a robot env (wrapped or not)."""
    return RobotDriver(env.unwrapped, np.random.default_rng(seed), ROBOT_STYLES[name], label=name)


def segment_is_clear(env: RobotEnv, start: Point, end: Point, clearance_m: float) -> bool:
    """True when every point of the segment keeps `clearance_m` from obstacles and walls
    (sampled every SAMPLE_SPACING_M)."""
    samples = max(2, math.ceil(math.dist(start, end) / SAMPLE_SPACING_M) + 1)
    return all(
        env.obstacle_distance(float(x), float(y)) >= clearance_m
        for x, y in zip(
            np.linspace(start[0], end[0], samples),
            np.linspace(start[1], end[1], samples),
            strict=True,
        )
    )


def _corners(obstacle: Obstacle, margin: float) -> list[Point]:
    """Points around an obstacle `margin` out (beyond its corners; around a cylinder, the
    corners of a circumscribed octagon)."""
    if isinstance(obstacle, BoxObstacle):
        hw, hh = obstacle.width / 2 + margin, obstacle.height / 2 + margin
        return [(obstacle.x + sx * hw, obstacle.y + sy * hh) for sx in (-1, 1) for sy in (-1, 1)]
    reach = (obstacle.radius + margin) / math.cos(math.pi / CYLINDER_CORNERS)
    return [
        (
            obstacle.x + reach * math.cos(2 * math.pi * k / CYLINDER_CORNERS),
            obstacle.y + reach * math.sin(2 * math.pi * k / CYLINDER_CORNERS),
        )
        for k in range(CYLINDER_CORNERS)
    ]


def plan_path(env: RobotEnv, start: Point, goal: Point, *, clearance_m: float) -> list[Point]:
    """The shortest path from `start` to `goal` keeping `clearance_m` from obstacles and
    walls: a visibility graph (start, goal, the obstacles' corners grown by the clearance;
    an edge wherever the straight segment keeps it), searched with networkx. ConfigError
    when the layout has none."""
    nodes = [start, goal]
    for obstacle in env.layout.obstacles:
        for corner in _corners(obstacle, clearance_m * CORNER_GROWTH):
            if env.obstacle_distance(*corner) >= clearance_m:
                nodes.append(corner)
    graph = nx.Graph()
    graph.add_nodes_from(range(len(nodes)))
    for i, a in enumerate(nodes):
        for j in range(i + 1, len(nodes)):
            if segment_is_clear(env, a, nodes[j], clearance_m):
                graph.add_edge(i, j, weight=math.dist(a, nodes[j]))
    try:
        route = nx.shortest_path(graph, 0, 1, weight="weight")
    except nx.NetworkXNoPath:
        raise ConfigError(
            f"no path from {start} to the goal {goal} keeps {clearance_m} m from the obstacles; "
            "draw another layout (another seed)"
        ) from None
    return [nodes[i] for i in route]


class RobotDriver:
    """Drives through waypoints: turns towards the next one and drives when facing it."""

    def __init__(
        self, env: RobotEnv, rng: np.random.Generator, style: RobotStyle, *, label: str
    ) -> None:
        self.env = env
        self.rng = rng
        self.style = style
        self.label = f"synthetic:{label}"
        self.path: list[Point] = []
        self.speed = style.speed[0]
        self.wander_heading = 0.0
        self._next = 1
        self._noise = 0.0

    def reset(self, observation: Any, info: Mapping[str, Any]) -> None:
        """Plan this episode's path (the env has drawn its layout) and draw its speed."""
        env, style = self.env, self.style
        start, goal = (env.state.x, env.state.y), env.goal
        if style.target == "goal":
            self.path = self._jittered(plan_path(env, start, goal, clearance_m=PLANNED_CLEARANCE_M))
        elif style.target == "clip":
            clip = self._clip_point(start, goal)
            first = plan_path(env, start, clip, clearance_m=env.config.robot_radius_m + 0.05)
            rest = plan_path(env, clip, goal, clearance_m=env.config.robot_radius_m + 0.05)
            self.path = first + rest[1:]
        else:
            self.path = [start]
            self.wander_heading = math.atan2(start[1] - goal[1], start[0] - goal[0])
        self.speed = float(self.rng.uniform(*style.speed))
        self._next = 1
        self._noise = 0.0

    def _jittered(self, path: list[Point]) -> list[Point]:
        jitter = self.style.waypoint_jitter_m
        if jitter <= 0:
            return path
        moved = [path[0]]
        for point in path[1:-1]:
            dx, dy = self.rng.normal(0.0, jitter, 2)
            moved.append((point[0] + float(dx), point[1] + float(dy)))
        return [*moved, path[-1]]

    def _clip_point(self, start: Point, goal: Point) -> Point:
        """The point CLIP_M from the surface of the obstacle nearest the start-goal segment,
        on the side facing that segment."""
        if not self.env.layout.obstacles:
            raise ConfigError("the bad robot demonstrator needs an obstacle; this layout has none")

        def nearest_on_segment(centre: Point) -> Point:
            sx, sy = goal[0] - start[0], goal[1] - start[1]
            length = max(sx * sx + sy * sy, 1e-12)
            t = min(max(((centre[0] - start[0]) * sx + (centre[1] - start[1]) * sy) / length, 0), 1)
            return (start[0] + t * sx, start[1] + t * sy)

        centres = [(o.x, o.y) for o in self.env.layout.obstacles]
        centre = min(centres, key=lambda c: math.dist(c, nearest_on_segment(c)))
        towards = nearest_on_segment(centre)
        if math.dist(towards, centre) < 1e-6:
            towards = start
        direction = math.atan2(towards[1] - centre[1], towards[0] - centre[0])
        # march out from the centre until the surface is CLIP_M away
        reach = 0.0
        while True:
            point = (
                centre[0] + reach * math.cos(direction),
                centre[1] + reach * math.sin(direction),
            )
            if self.env.obstacle_distance(*point) >= CLIP_M or reach > self.env.width:
                return point
            reach += 0.02

    def act(self, observation: Any, info: Mapping[str, Any]) -> CarControls:
        env, style = self.env, self.style
        s = env.state
        self._noise = NOISE_MEMORY * self._noise + float(self.rng.normal(0.0, style.steering_noise))
        if style.target == "wander":
            self.wander_heading += float(self.rng.normal(0.0, 0.1))
            return self._controls(self.wander_heading - s.theta, self.speed)
        while self._next < len(self.path) - 1 and (
            math.dist((s.x, s.y), self.path[self._next]) < style.waypoint_reached_m
        ):
            self._next += 1
        target = self.path[min(self._next, len(self.path) - 1)]
        error = math.atan2(target[1] - s.y, target[0] - s.x) - s.theta
        remaining = math.dist((s.x, s.y), target)
        speed = min(self.speed, remaining / (env.config.max_linear_m_s * env.step_seconds) / 2)
        return self._controls(error, speed)

    def _controls(self, heading_error: float, speed: float) -> CarControls:
        """Turn towards the heading (proportionally, angular speed as a fraction of its top),
        drive at `speed` scaled down while facing away (turning on the spot beyond 60 degrees)."""
        error = math.remainder(heading_error, 2 * math.pi)
        turn = float(np.clip(2.0 * error, -1.0, 1.0))
        forward = speed * max(0.0, math.cos(error) * 2 - 1)
        steering = float(np.clip(-turn + self._noise, -1.0, 1.0))
        return CarControls(steering, float(np.clip(forward, 0.0, 1.0)), 0.0, 1)

    def to_action(self, intent: CarControls) -> Any:
        return self.env.action_from_controls(*intent)

    def raw(self, intent: CarControls) -> dict[str, Any]:
        steering, throttle, brake, gear = intent
        return {
            "steering": float(steering),
            "throttle": float(throttle),
            "brake": float(brake),
            "gear": int(gear),
        }
