"""A differential-drive mobile robot with the MiR100's limits among random obstacles.

Id `peg_studio/MobileRobot-v0`, the analog of the paper's MiR100 navigation
study. The robot is a unicycle: each env step of `1 / control_hz` s holds the
commanded linear velocity v (m/s) and angular velocity omega (rad/s,
counter-clockwise positive, heading theta from +x) and integrates the arc
exactly. The area is a walled `area_m` x `area_m` square; every reset draws,
from the env's seeded generator, `obstacles` obstacles (boxes and cylinders,
kind drawn per obstacle), a start pose and a goal at least
`min_goal_distance_m` from the start, all clear of the obstacles and walls.
`reset(options={"layout": RobotLayout(...)})` uses a given layout instead.

Action: Box([-1, 1]^2), float32, `[linear, angular]`, the two velocities as
fractions of `max_linear_m_s` (0.5, the MiR100's) and `max_angular_rad_s`
(0.7). `action_from_controls(steering, throttle, brake, gear)` drives it with
the car's controls: steering is the angular velocity with the project's sign
(+1 the driver's right, clockwise, so omega = -steering x max), and the
pedals the linear velocity, `gear x (throttle - brake)`: forward on throttle,
backward on the brake (keyboard Up / Down), the other way round in reverse.

Laser: `laser_readings` (1022, the MiR100's front and back scanners together)
ranges over the full circle from the robot's centre, reading i at i x 2 pi /
1022 from the heading, from pymunk segment queries against obstacles and walls,
capped at `laser_range_m` (29). The observation downsamples it to
`laser_observed` (16) readings by min-pooling: reading k is the laser's
minimum over the sector of 2 pi / 16 centred k x 2 pi / 16 from the heading,
so that an obstacle's nearest point between two rays is not missed (picking
every 64th ray read up to 0.15 m more than the nearest obstacle at the edge of
the clearance). The minimum is exact and costs 16 rays, not 1022: over a
convex shape cut by a sector it lies at the shape's nearest point if that
falls inside the sector, or else on one of the sector's two edge rays.

Observation: Box float32 `[d_goal, angle_goal, v, omega, laser x 16]`: the
goal in polar coordinates in the robot's frame (m; rad, counter-clockwise from
the heading, in [-pi, pi]), the twist, the min-pooled laser (m).

Signals: `d_obs`, the distance (m) from the robot's centre to the nearest
obstacle or wall surface (negative inside an obstacle); `d_goal` (m) to the
goal; `x`, `y` (m); `v` (m/s); `omega` (rad/s); `power` (W), the motors' power
for the twist, `linear_power_w x |v| / max_linear + angular_power_w x |omega| /
max_angular` (the proportions of the paper's power terms, 0.30 and 0.03 per unit
action); `t` (s since reset). Params: `width`, `height`.

Episodes terminate on reaching the goal (d_goal < goal_tolerance_m, event
"goal") and on touching an obstacle or wall (d_obs < robot_radius_m, event
"collision"); they are truncated after `max_steps`. The env's own reward is
the progress towards the goal in metres; the training rewards (the expert
reward, the learned one) are wrappers (`peg_studio.worlds.robot.learning`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import pymunk
from gymnasium import spaces

from peg_studio.errors import ConfigError
from peg_studio.sim.canvas import Canvas
from peg_studio.sim.config import config_from_mapping
from peg_studio.sim.render import CanvasRendering, driving_keys_to_action, render_metadata
from peg_studio.sim.signals import Signal
from peg_studio.worlds.car.layouts import (
    BoxObstacle,
    CircleObstacle,
    Obstacle,
    draw_clearance,
    draw_obstacles,
)

__all__ = ["RobotConfig", "RobotEnv", "RobotLayout", "RobotState"]

SIGNALS = {
    "d_obs": Signal("m"),
    "d_goal": Signal("m"),
    "x": Signal("m"),
    "y": Signal("m"),
    "v": Signal("m/s"),
    "omega": Signal("rad/s"),
    "power": Signal("W"),
    "t": Signal("s"),
}
PARAMS = ("width", "height")
OBSTACLE_CATEGORY, WALL_CATEGORY = 0b01, 0b10
PLACEMENT_TRIES = 1000
"""Draws of a pose or an obstacle before a layout is declared impossible."""
ROBOT_LENGTH_M, ROBOT_WIDTH_M = 0.89, 0.58
"""The MiR100's footprint, as drawn."""


@dataclass(frozen=True)
class RobotConfig:
    """Robot settings; a task file's `env_config` table holds these keys."""

    area_m: float = 20.0
    """Side of the walled square area (m)."""
    obstacles: int = 3
    """Obstacles drawn per episode."""
    box_side_m: tuple[float, float] = (0.5, 2.0)
    """Range of a box obstacle's width and height (m)."""
    cylinder_radius_m: tuple[float, float] = (0.25, 1.0)
    """Range of a cylinder obstacle's radius (m)."""
    max_linear_m_s: float = 0.5
    """Top linear speed, either way (m/s)."""
    max_angular_rad_s: float = 0.7
    """Top angular speed, either way (rad/s)."""
    control_hz: float = 5.0
    """Env steps (decisions, recorded samples) per second."""
    robot_radius_m: float = 0.4
    """The robot touches an obstacle or wall when d_obs falls below this (m)."""
    placement_clearance_m: float = 1.0
    """Least d_obs of the start and the goal when they are drawn (m)."""
    goal_tolerance_m: float = 0.2
    """The goal is reached when d_goal falls below this (m)."""
    min_goal_distance_m: float = 1.0
    """Least distance between the start and the goal (m)."""
    max_steps: int = 500
    """Env steps after which an episode is truncated."""
    laser_readings: int = 1022
    """Laser readings over the full circle."""
    laser_range_m: float = 29.0
    """Longest laser reading (m)."""
    laser_observed: int = 16
    """Readings of the observation, each the laser's minimum over its sector of the circle."""
    linear_power_w: float = 30.0
    """Motor power at full linear speed (W)."""
    angular_power_w: float = 3.0
    """Motor power at full angular speed (W)."""

    def validate(self, prefix: str = "") -> None:
        """Range checks that the types alone do not express."""
        for name in (
            "area_m",
            "max_linear_m_s",
            "max_angular_rad_s",
            "control_hz",
            "robot_radius_m",
            "goal_tolerance_m",
            "laser_range_m",
        ):
            if not getattr(self, name) > 0:
                raise ConfigError(f"{prefix}{name} must be > 0, got {getattr(self, name)}")
        for name in ("placement_clearance_m", "min_goal_distance_m", "linear_power_w"):
            if getattr(self, name) < 0:
                raise ConfigError(f"{prefix}{name} must be >= 0, got {getattr(self, name)}")
        if self.angular_power_w < 0 or self.obstacles < 0:
            raise ConfigError(f"{prefix}angular_power_w and obstacles must be >= 0")
        for name in ("box_side_m", "cylinder_radius_m"):
            low, high = getattr(self, name)
            if not 0 < low <= high:
                raise ConfigError(f"{prefix}{name} must be [low, high] with 0 < low <= high")
        if self.max_steps < 1 or not 1 <= self.laser_observed <= self.laser_readings:
            raise ConfigError(
                f"{prefix}max_steps must be >= 1 and 1 <= laser_observed <= laser_readings"
            )
        if self.placement_clearance_m < self.robot_radius_m:
            raise ConfigError(
                f"{prefix}placement_clearance_m ({self.placement_clearance_m}) must be at least "
                f"robot_radius_m ({self.robot_radius_m})"
            )


@dataclass(frozen=True)
class RobotLayout:
    """One episode's area: start pose (x, y in m, heading in rad from +x), goal, obstacles."""

    start: tuple[float, float, float]
    goal: tuple[float, float]
    obstacles: tuple[Obstacle, ...]
    width: float = 20.0
    height: float = 20.0


@dataclass(frozen=True)
class RobotState:
    """Pose and twist: x, y (m), theta (rad in [-pi, pi]), v (m/s), omega (rad/s)."""

    x: float
    y: float
    theta: float
    v: float = 0.0
    omega: float = 0.0


class RobotEnv(CanvasRendering, gym.Env):
    """The mobile robot; keyword arguments are RobotConfig fields (see the module doc)."""

    # gymnasium declares `metadata` on instances, but reads and documents it as a class attribute
    metadata: ClassVar[dict[str, Any]] = render_metadata(fps=5)  # type: ignore[misc]
    CONFIG = RobotConfig
    SIGNALS = SIGNALS
    PARAMS = PARAMS
    world_y_up = True
    """Drawing: y grows upward, as in the area."""

    def __init__(self, render_mode: str | None = None, **config: Any) -> None:
        self.set_render_mode(render_mode)
        self.config = config_from_mapping(RobotConfig, config, "MobileRobot config")
        c = self.config
        self.width = self.height = float(c.area_m)
        self.step_seconds = 1.0 / c.control_hz
        self.max_steps = c.max_steps
        self._diagonal = math.hypot(self.width, self.height)
        self._obstacle_filter = pymunk.ShapeFilter(mask=OBSTACLE_CATEGORY | WALL_CATEGORY)
        self.laser_angles = np.arange(c.laser_readings) * (2 * math.pi / c.laser_readings)
        """Directions of the laser readings relative to the heading (rad)."""
        self.sector_width = 2 * math.pi / c.laser_observed
        """Angle (rad) of each sector the observation's laser readings pool over."""
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        low = [0.0, -math.pi, -c.max_linear_m_s, -c.max_angular_rad_s]
        high = [self._diagonal, math.pi, c.max_linear_m_s, c.max_angular_rad_s]
        self.observation_space: spaces.Box = spaces.Box(
            np.array(low + [0.0] * c.laser_observed, np.float32),
            np.array(high + [c.laser_range_m] * c.laser_observed, np.float32),
            dtype=np.float32,
        )
        self.layout = self.draw_layout(np.random.default_rng(0))
        self.state = RobotState(*self.layout.start)
        self.t = 0
        self.trail: list[tuple[float, float]] = []
        self.event: str | None = None

    # --- world -------------------------------------------------------------------------------

    def draw_layout(self, rng: np.random.Generator) -> RobotLayout:
        """Obstacles, then a start pose and a goal clear of them, drawn from `rng`; the
        physics space becomes the new layout's."""
        c = self.config
        obstacles: list[Obstacle] = []
        for _ in range(c.obstacles):
            if rng.random() < 0.5:
                w, h = rng.uniform(*c.box_side_m, size=2)
                x, y = rng.uniform(max(w, h) / 2, c.area_m - max(w, h) / 2, size=2)
                obstacles.append(BoxObstacle(float(x), float(y), float(w), float(h)))
            else:
                r = float(rng.uniform(*c.cylinder_radius_m))
                x, y = rng.uniform(r, c.area_m - r, size=2)
                obstacles.append(CircleObstacle(float(x), float(y), r))
        self.space = self._build_space(obstacles)
        start = self._free_point(rng, None)
        goal = self._free_point(rng, start)
        heading = float(rng.uniform(-math.pi, math.pi))
        return RobotLayout(
            (start[0], start[1], heading), goal, tuple(obstacles), self.width, self.height
        )

    def _free_point(
        self, rng: np.random.Generator, away_from: tuple[float, float] | None
    ) -> tuple[float, float]:
        c = self.config
        for _ in range(PLACEMENT_TRIES):
            x, y = (float(v) for v in rng.uniform(0.0, c.area_m, size=2))
            far = away_from is None or math.dist((x, y), away_from) >= c.min_goal_distance_m
            if far and self.obstacle_distance(x, y) >= c.placement_clearance_m:
                return (x, y)
        raise ConfigError(
            f"no free place for the robot in a {c.area_m} m area with {c.obstacles} obstacles "
            f"and {c.placement_clearance_m} m clearance; use fewer or smaller obstacles"
        )

    def _build_space(self, obstacles: tuple[Obstacle, ...] | list[Obstacle] | None = None) -> Any:
        space = pymunk.Space()
        body = space.static_body
        shapes: list[pymunk.Shape] = []
        for obstacle in self.layout.obstacles if obstacles is None else obstacles:
            if isinstance(obstacle, BoxObstacle):
                shape: pymunk.Shape = pymunk.Poly(body, obstacle.vertices)
            else:
                shape = pymunk.Circle(body, obstacle.radius, (obstacle.x, obstacle.y))
            shape.filter = pymunk.ShapeFilter(categories=OBSTACLE_CATEGORY)
            shapes.append(shape)
        w, h = self.width, self.height
        corners = [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)]
        for start, end in zip(corners, corners[1:] + corners[:1], strict=True):
            wall = pymunk.Segment(body, start, end, 0.0)
            wall.filter = pymunk.ShapeFilter(categories=WALL_CATEGORY)
            shapes.append(wall)
        space.add(*shapes)
        return space

    @property
    def goal(self) -> tuple[float, float]:
        return self.layout.goal

    def obstacle_distance(self, x: float, y: float) -> float:
        """Signed distance (m) from (x, y) to the nearest obstacle or wall; negative inside."""
        hit = self.space.point_query_nearest((x, y), 2 * self._diagonal, self._obstacle_filter)
        distance = float(hit.distance) if hit is not None else self._diagonal
        if not (0.0 <= x <= self.width and 0.0 <= y <= self.height):
            return -abs(distance)
        return distance

    def goal_distance(self, x: float, y: float) -> float:
        return math.hypot(x - self.goal[0], y - self.goal[1])

    def laser(self, readings: np.ndarray | None = None) -> np.ndarray:
        """Laser ranges (m) from the robot's centre, capped at laser_range_m: every reading,
        or those at the given indices of `laser_angles`."""
        return self._cast(self.laser_angles if readings is None else self.laser_angles[readings])

    def _cast(self, angles: np.ndarray) -> np.ndarray:
        """Ranges (m) of rays at `angles` (rad from the heading), capped at laser_range_m."""
        s, reach = self.state, self.config.laser_range_m
        ranges = np.full(len(angles), reach)
        for i, angle in enumerate(angles):
            direction = s.theta + float(angle)
            end = (s.x + reach * math.cos(direction), s.y + reach * math.sin(direction))
            hit = self.space.segment_query_first((s.x, s.y), end, 0.0, self._obstacle_filter)
            if hit is not None:
                ranges[i] = hit.alpha * reach
        return ranges

    def pooled_laser(self) -> tuple[np.ndarray, np.ndarray]:
        """The laser's minimum (m) over each of the `laser_observed` sectors, sector k centred
        k x sector_width from the heading, and the direction (rad from the heading) where
        it lies: a shape's nearest point inside the sector or a hit on one of its edge rays
        (see the module doc)."""
        s, width, count = self.state, self.sector_width, self.config.laser_observed
        edges = (np.arange(count) + 0.5) * width  # edge k lies between sectors k and k + 1
        edge_ranges = self._cast(edges)
        previous_ranges, previous_edges = np.roll(edge_ranges, 1), np.roll(edges, 1)
        ranges = np.minimum(edge_ranges, previous_ranges)
        directions = np.where(edge_ranges <= previous_ranges, edges, previous_edges)
        reach = self.config.laser_range_m
        for hit in self.space.point_query((s.x, s.y), reach, self._obstacle_filter):
            distance = max(float(hit.distance), 0.0)
            bearing = (math.atan2(hit.point.y - s.y, hit.point.x - s.x) - s.theta) % (2 * math.pi)
            sector = int((bearing + width / 2) // width) % count
            if distance < ranges[sector]:
                ranges[sector], directions[sector] = distance, bearing
        return ranges, directions

    def power(self, v: float, omega: float) -> float:
        """The motors' power (W) for a twist (see the module doc)."""
        c = self.config
        return (
            c.linear_power_w * abs(v) / c.max_linear_m_s
            + c.angular_power_w * abs(omega) / c.max_angular_rad_s
        )

    # --- controls ----------------------------------------------------------------------------

    @staticmethod
    def action_from_controls(
        steering: float, throttle: float, brake: float, gear: int = 1
    ) -> np.ndarray:
        """The env action for a person's controls (see the module doc for the mapping)."""
        if not -1.0 <= steering <= 1.0:
            raise ConfigError(f"steering must be in [-1, 1], got {steering}")
        for name, pedal in (("throttle", throttle), ("brake", brake)):
            if not 0.0 <= pedal <= 1.0:
                raise ConfigError(f"{name} must be in [0, 1], got {pedal}")
        if gear not in (1, -1):
            raise ConfigError(f"gear must be +1 (forward) or -1 (reverse), got {gear}")
        return np.array([gear * (throttle - brake), -steering], dtype=np.float32)

    @classmethod
    def get_keys_to_action(cls) -> dict[str, np.ndarray]:
        """W forward, S back, A and D turn (alone or while driving), for
        `gymnasium.utils.play.play(..., noop=RobotEnv.action_from_controls(0, 0, 0))`."""
        return driving_keys_to_action(cls.action_from_controls)

    # --- gymnasium API -----------------------------------------------------------------------

    def signals(self) -> dict[str, float]:
        """The STL signals of the current state (see the module doc)."""
        s = self.state
        return {
            "d_obs": self.obstacle_distance(s.x, s.y),
            "d_goal": self.goal_distance(s.x, s.y),
            "x": float(s.x),
            "y": float(s.y),
            "v": float(s.v),
            "omega": float(s.omega),
            "power": self.power(s.v, s.omega),
            "t": self.t * self.step_seconds,
        }

    def params(self) -> dict[str, float]:
        return {"width": float(self.width), "height": float(self.height)}

    @classmethod
    def params_of_map(cls, config: Mapping[str, Any], recorded_map: Any) -> dict[str, float]:
        """The params of an episode of a task with `config`: the area's size, from the config
        (a session header's map and params are not trusted)."""
        area = config_from_mapping(RobotConfig, config, "MobileRobot config").area_m
        return {"width": float(area), "height": float(area)}

    def _observation(self) -> np.ndarray:
        s = self.state
        bearing = math.atan2(self.goal[1] - s.y, self.goal[0] - s.x) - s.theta
        values = np.concatenate(
            [
                [self.goal_distance(s.x, s.y), math.remainder(bearing, 2 * math.pi), s.v, s.omega],
                self.pooled_laser()[0],
            ]
        )
        space = self.observation_space
        clipped: np.ndarray = np.clip(values, space.low, space.high).astype(np.float32)
        return clipped

    def _info(self) -> dict[str, Any]:
        return {"signals": self.signals(), "event": self.event}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        layout = (options or {}).get("layout")
        if layout is None:
            self.layout = self.draw_layout(self.np_random)
        elif isinstance(layout, RobotLayout):
            self.layout = layout
            self.space = self._build_space()
        else:
            raise ConfigError(
                f"reset's layout option must be a RobotLayout, got {type(layout).__name__}"
            )
        self.state = RobotState(*self.layout.start)
        self.t = 0
        self.event = None
        self.trail = [(self.state.x, self.state.y)]
        info = self._info()
        info["params"] = self.params()
        self.show_frame()
        return self._observation(), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        action = np.asarray(action, dtype=np.float32)
        if action.shape != self.action_space.shape or not np.all(np.isfinite(action)):
            raise ConfigError(
                "MobileRobot action must be 2 finite numbers [linear, angular], "
                f"got {action.tolist()!r}"
            )
        linear, angular = np.clip(action, -1.0, 1.0).astype(float)
        c, s, dt = self.config, self.state, self.step_seconds
        v, omega = linear * c.max_linear_m_s, angular * c.max_angular_rad_s
        if abs(omega * dt) > 1e-9:
            radius = v / omega
            x = s.x + radius * (math.sin(s.theta + omega * dt) - math.sin(s.theta))
            y = s.y - radius * (math.cos(s.theta + omega * dt) - math.cos(s.theta))
        else:
            x, y = s.x + v * math.cos(s.theta) * dt, s.y + v * math.sin(s.theta) * dt
        before = self.goal_distance(s.x, s.y)
        self.state = RobotState(x, y, math.remainder(s.theta + omega * dt, 2 * math.pi), v, omega)
        self.t += 1
        self.trail.append((x, y))
        if self.obstacle_distance(x, y) < c.robot_radius_m:
            self.event = "collision"
        elif self.goal_distance(x, y) < c.goal_tolerance_m:
            self.event = "goal"
        terminated = self.event is not None
        truncated = not terminated and self.t >= self.max_steps
        reward = before - self.goal_distance(x, y)
        self.show_frame()
        return self._observation(), float(reward), terminated, truncated, self._info()

    # --- drawing -----------------------------------------------------------------------------

    @property
    def world_bounds(self) -> tuple[float, float, float, float]:
        return (0.0, 0.0, float(self.width), float(self.height))

    def draw(self, canvas: Canvas) -> None:
        """Area, obstacles, goal, start, trail, the observed laser minima and the robot (y up)."""
        canvas.rect(0.0, 0.0, self.width, self.height, "free")
        draw_obstacles(canvas, self.layout.obstacles)
        canvas.circle(*self.goal, max(self.config.goal_tolerance_m, 0.3), "goal")
        canvas.circle(*self.layout.start[:2], 0.3, "start", outline=True)
        if len(self.trail) > 1:
            canvas.line(self.trail, "trail", width=0.08)
        s = self.state
        ranges, directions = self.pooled_laser()
        for angle, reach in zip(directions, ranges, strict=True):
            direction = s.theta + float(angle)
            end = (s.x + reach * math.cos(direction), s.y + reach * math.sin(direction))
            canvas.line([(s.x, s.y), end], "sensor", width=0.03)
        canvas.polygon(self.outline(), "agent")
        nose = (
            s.x + ROBOT_LENGTH_M / 2 * math.cos(s.theta),
            s.y + ROBOT_LENGTH_M / 2 * math.sin(s.theta),
        )
        canvas.line([(s.x, s.y), nose], "text", width=0.06)

    def draw_limit(
        self, canvas: Canvas, signal: str, level: float, *, keep_above: bool
    ) -> str | None:
        """Draw where `signal` breaks a bound, role "limit"; say what it is, in words.

        `d_obs` >= level is a band of `level` m around every obstacle and along the walls;
        a bound on `x` or `y` at the area's edge is the wall itself. None (nothing drawn)
        for another signal or bound.
        """
        if signal == "d_obs" and keep_above and level > 0:
            draw_clearance(canvas, self.layout.obstacles, level)
            w, h = self.width, self.height
            for x, y, bw, bh in (
                (0.0, 0.0, w, level),
                (0.0, h - level, w, level),
                (0.0, 0.0, level, h),
                (w - level, 0.0, level, h),
            ):
                canvas.rect(x, y, bw, bh, "limit")
            inner = [(level, level), (w - level, level), (w - level, h - level), (level, h - level)]
            canvas.polygon(inner, "limit", outline=True)
            return f"within {level:g} m of an obstacle or wall"
        extent = {"x": self.width, "y": self.height}.get(signal)
        if extent is None or level != (0.0 if keep_above else extent):
            return None
        if signal == "x":
            canvas.line([(level, 0.0), (level, self.height)], "limit", width=0.15)
        else:
            canvas.line([(0.0, level), (self.width, level)], "limit", width=0.15)
        return "outside the area"

    def outline(self) -> list[tuple[float, float]]:
        """The robot's footprint (ROBOT_LENGTH_M x ROBOT_WIDTH_M) around its centre."""
        s = self.state
        cos, sin = math.cos(s.theta), math.sin(s.theta)
        half_l, half_w = ROBOT_LENGTH_M / 2, ROBOT_WIDTH_M / 2
        corners = [(half_l, half_w), (-half_l, half_w), (-half_l, -half_w), (half_l, -half_w)]
        return [(s.x + a * cos - b * sin, s.y + a * sin + b * cos) for a, b in corners]
