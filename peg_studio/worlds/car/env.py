"""The paper's 2D kinematic car in a 30 x 25 m workspace, as a gymnasium env.

Id `peg_studio/Car2D-v0` (docs/method.md §7.2). The model, with process noise
n ~ N(0, s^2) drawn from the env's seeded generator:

    x' = v cos(theta) + n_x,  y' = v sin(theta) + n_y,
    v' = u1 * u2 - r sign(v) (acceleration times gear +-1, rolling resistance),
    theta' = -v tan(psi) / L,  psi' = u3.

L is `wheelbase_m` (1 m gives the paper's |theta'| = v tan|psi|); r is
`rolling_resistance_m_s2` (0, the paper's model, coasts forever). Each env step
integrates `sim_hz / control_hz` physics steps of `dt = 1 / sim_hz` s, so the
motion never depends on a frame rate. Within a physics step the inputs are
constant and the arc is integrated exactly, so a fixed steering angle drives a
circle of radius L / tan|psi|.

Steering sign, one convention for every steering value in the project (the
action, a person's `ControlState`, wheel profiles, CAN files, demonstrators)
and for psi: **positive is the driver's right**, clockwise seen from above
(with y up, as the workspace is drawn). The heading theta is counted
counter-clockwise from +x, so steering right lowers it, hence the minus sign
in theta' (the paper's theta' = v tan(psi) is the same car with psi counted to the left).

Action: Box([-1, 1]^3), float32, `[longitudinal, steering, gear]`:
- longitudinal > 0 is throttle, u1 = longitudinal * max_accel_m_s2 in the
  gear's direction; < 0 is the brake, slowing the car by
  -longitudinal * max_brake_m_s2 towards standstill (never reversing it);
  rolling resistance slows it by rolling_resistance_m_s2 towards standstill
  whatever the pedals;
- steering is the commanded steering angle as a fraction of max_steer_rad,
  +1 full right; the wheels turn towards it at most max_steer_rate_rad_s (u3);
- gear >= 0 is forward (+1), < 0 is reverse (-1).
`action_from_controls(steering, throttle, brake, gear)` builds it from a
person's controls.

Observation: Box float32 `[x, y, theta, v, x', y', theta', v', psi]`
(the paper's state plus the steering angle, which makes it Markov), then,
with `sensors = true`, `n_rays` range readings (m, capped at sensor_range_m)
spread evenly around the heading, from pymunk segment queries against the
obstacles and the workspace walls. Values are clipped to the space's bounds,
which extend 5 m beyond the workspace (an episode ends at the border anyway).

Signals: `d_obs`, the Euclidean distance from the car's centre to the nearest
obstacle boundary (pymunk `point_query_nearest`; negative inside an obstacle;
the workspace diagonal when the layout has no obstacle); `d_goal`, the
distance from the car's centre to the goal's centre; `x`, `y` (m), `v` (m/s),
`theta` (rad in [-pi, pi)), `t` (s since reset). Params: `width`, `height`.

Episodes terminate on reaching the goal (d_goal < goal_tolerance_m), on a
collision (d_obs < car_radius_m) and on leaving the workspace (hard
violations), with `info["event"]` "goal", "collision" or "left_workspace"
(None while driving); they are truncated after max_steps. Reward: metres of progress
towards the goal, +10 at the goal, -10 on a collision or leaving the workspace.
World drawing coordinates are the workspace's, with y up (`world_y_up`).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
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
from peg_studio.worlds.car.batch import CarBatch
from peg_studio.worlds.car.layouts import (
    BoxObstacle,
    CarLayout,
    CircleObstacle,
    draw_clearance,
    draw_obstacles,
    get_layout,
)
from peg_studio.worlds.car.paths import GoalPathDistance, goal_path_distance

__all__ = ["CarConfig", "CarControls", "CarEnv", "CarState"]

SIGNALS = {
    "d_obs": Signal("m"),
    "d_goal": Signal("m"),
    "x": Signal("m"),
    "y": Signal("m"),
    "v": Signal("m/s"),
    "theta": Signal("rad"),
    "t": Signal("s"),
}
PARAMS = ("width", "height")
STATE_FIELDS = ("x", "y", "theta", "v", "dx", "dy", "dtheta", "dv", "psi")
OBSTACLE_CATEGORY, WALL_CATEGORY = 0b01, 0b10
OBSERVATION_MARGIN_M = 5.0
GOAL_BONUS, VIOLATION_PENALTY = 10.0, 10.0
CAR_LENGTH_M, CAR_WIDTH_M = 2.0, 1.0


@dataclass(frozen=True)
class CarConfig:
    """Car settings; a task file's `env_config` table holds these keys."""

    layout: str = "paper"
    """Workspace layout name (see `peg_studio.worlds.car.layouts.LAYOUTS`)."""
    sim_hz: float = 20.0
    """Physics steps per second of simulated time."""
    control_hz: float = 10.0
    """Env steps (decisions, recorded samples) per second; sim_hz must be a whole multiple."""
    max_steer_rad: float = 0.6
    """Largest steering angle psi (rad), either way (positive psi is to the driver's right)."""
    max_steer_rate_rad_s: float = 3.0
    """Fastest change of the steering angle, |u3| (rad/s)."""
    max_speed_m_s: float = 6.0
    """Top forward speed (m/s)."""
    max_reverse_speed_m_s: float = 2.0
    """Top reverse speed (m/s)."""
    max_accel_m_s2: float = 3.0
    """Acceleration at full throttle, |u1| (m/s^2)."""
    max_brake_m_s2: float = 6.0
    """Deceleration at full brake (m/s^2)."""
    rolling_resistance_m_s2: float = 0.0
    """Deceleration from rolling resistance (m/s^2), towards standstill whatever the pedals:
    a released pedal stops the car from v m/s in v / r s; 0 is the paper's model, which coasts."""
    wheelbase_m: float = 1.0
    """L in theta' = -v tan(psi) / L (m); 1 m is the paper's model."""
    noise_std_m_s: float = 0.05
    """Standard deviation s of the process noise on x' and y' (m/s)."""
    car_radius_m: float = 1.0
    """The car touches an obstacle when d_obs falls below this (m)."""
    goal_tolerance_m: float = 1.0
    """The goal is reached when d_goal falls below this (m): the specs' delta."""
    start_jitter_m: float = 0.3
    """Standard deviation of the start position around the layout's (m), per episode."""
    start_jitter_rad: float = 0.05
    """Standard deviation of the start heading around the layout's (rad), per episode."""
    max_steps: int = 600
    """Env steps after which an episode is truncated."""
    sensors: bool = False
    """Append range-sensor readings to the observation."""
    n_rays: int = 8
    """Number of range-sensor rays."""
    sensor_range_m: float = 10.0
    """Longest range reading (m)."""

    def validate(self, prefix: str = "") -> None:
        """Range checks that the types alone do not express."""
        get_layout(self.layout)
        positive = (
            "sim_hz",
            "control_hz",
            "max_steer_rad",
            "max_steer_rate_rad_s",
            "max_speed_m_s",
            "max_accel_m_s2",
            "max_brake_m_s2",
            "wheelbase_m",
            "car_radius_m",
            "goal_tolerance_m",
            "sensor_range_m",
        )
        for name in positive:
            if not getattr(self, name) > 0:
                raise ConfigError(f"{prefix}{name} must be > 0, got {getattr(self, name)}")
        for name in (
            "max_reverse_speed_m_s",
            "rolling_resistance_m_s2",
            "noise_std_m_s",
            "start_jitter_m",
            "start_jitter_rad",
        ):
            if getattr(self, name) < 0:
                raise ConfigError(f"{prefix}{name} must be >= 0, got {getattr(self, name)}")
        if not self.max_steer_rad < math.pi / 2:
            raise ConfigError(f"{prefix}max_steer_rad must be below pi/2, got {self.max_steer_rad}")
        ratio = self.sim_hz / self.control_hz
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ConfigError(
                f"{prefix}sim_hz ({self.sim_hz}) must be a whole multiple of control_hz "
                f"({self.control_hz})"
            )
        if self.max_steps < 1 or self.n_rays < 1:
            raise ConfigError(f"{prefix}max_steps and n_rays must be at least 1")


@dataclass(frozen=True)
class CarControls:
    """A person's (or a demonstrator's) controls: steering [-1, 1] (+1 full right), pedals [0, 1],
    gear +-1."""

    steering: float
    throttle: float
    brake: float
    gear: int = 1

    def __iter__(self) -> Iterator[float]:
        return iter((self.steering, self.throttle, self.brake, self.gear))


@dataclass(frozen=True)
class CarState:
    """The car's full state: pose (m, rad), speed (m/s), the last physics step's rates, and the
    steering angle psi (rad, positive to the right)."""

    x: float
    y: float
    theta: float
    v: float
    dx: float = 0.0
    dy: float = 0.0
    dtheta: float = 0.0
    dv: float = 0.0
    psi: float = 0.0

    def as_array(self) -> np.ndarray:
        return np.array([getattr(self, name) for name in STATE_FIELDS], dtype=np.float64)


def _wrap_angle(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


class CarEnv(CanvasRendering, gym.Env):
    """The kinematic car; keyword arguments are CarConfig fields (see the module doc)."""

    # gymnasium declares `metadata` on instances, but reads and documents it as a class attribute
    metadata: ClassVar[dict[str, Any]] = render_metadata(fps=10)  # type: ignore[misc]
    CONFIG = CarConfig
    SIGNALS = SIGNALS
    PARAMS = PARAMS
    world_y_up = True
    """Drawing: y grows upward, as in the workspace."""

    def __init__(self, render_mode: str | None = None, **config: Any) -> None:
        self.set_render_mode(render_mode)
        self.config = config_from_mapping(CarConfig, config, "Car2D config")
        self.layout: CarLayout = get_layout(self.config.layout)
        self.width, self.height = self.layout.width, self.layout.height
        self.goal = self.layout.goal
        self.dt = 1.0 / self.config.sim_hz
        self.substeps = round(self.config.sim_hz / self.config.control_hz)
        self.step_seconds = self.dt * self.substeps
        self.max_steps = self.config.max_steps
        self.space = self._build_space()
        self.obstacles = tuple(
            s for s in self.space.shapes if s.filter.categories == OBSTACLE_CATEGORY
        )
        self._obstacle_filter = pymunk.ShapeFilter(mask=OBSTACLE_CATEGORY)
        self._ray_filter = pymunk.ShapeFilter(mask=OBSTACLE_CATEGORY | WALL_CATEGORY)
        self._diagonal = math.hypot(self.width, self.height)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        self.observation_space: spaces.Box = self._observation_space()
        self.state = CarState(*self.layout.start, v=0.0)
        self.t = 0
        self.trail: list[tuple[float, float]] = []
        self.event: str | None = None

    # --- world -------------------------------------------------------------------------------

    def _build_space(self) -> pymunk.Space:
        space = pymunk.Space()
        body = space.static_body
        shapes: list[pymunk.Shape] = []
        for obstacle in self.layout.obstacles:
            if isinstance(obstacle, BoxObstacle):
                shapes.append(pymunk.Poly(body, obstacle.vertices))
            elif isinstance(obstacle, CircleObstacle):
                shapes.append(pymunk.Circle(body, obstacle.radius, (obstacle.x, obstacle.y)))
        for shape in shapes:
            shape.filter = pymunk.ShapeFilter(categories=OBSTACLE_CATEGORY)
        w, h = self.width, self.height
        corners = [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)]
        for start, end in zip(corners, corners[1:] + corners[:1], strict=True):
            wall = pymunk.Segment(body, start, end, 0.0)
            wall.filter = pymunk.ShapeFilter(categories=WALL_CATEGORY)
            shapes.append(wall)
        space.add(*shapes)
        return space

    def _observation_space(self) -> spaces.Box:
        c = self.config
        m = OBSERVATION_MARGIN_M
        top_speed = max(c.max_speed_m_s, c.max_reverse_speed_m_s)
        rate = top_speed + 10 * c.noise_std_m_s + 1.0
        turn = top_speed * math.tan(c.max_steer_rad) / c.wheelbase_m + 1.0
        accel = max(c.max_accel_m_s2, c.max_brake_m_s2) + 1.0
        low = [-m, -m, -math.pi, -c.max_reverse_speed_m_s, -rate, -rate, -turn, -accel]
        high = [self.width + m, self.height + m, math.pi, c.max_speed_m_s, rate, rate, turn, accel]
        low.append(-c.max_steer_rad)
        high.append(c.max_steer_rad)
        if c.sensors:
            low += [0.0] * c.n_rays
            high += [c.sensor_range_m] * c.n_rays
        return spaces.Box(np.array(low, np.float32), np.array(high, np.float32), dtype=np.float32)

    def obstacle_distance(self, x: float, y: float) -> float:
        """Signed distance (m) from (x, y) to the nearest obstacle boundary; negative inside."""
        hit = self.space.point_query_nearest((x, y), 4 * self._diagonal, self._obstacle_filter)
        return float(hit.distance) if hit is not None else self._diagonal

    def goal_distance(self, x: float, y: float) -> float:
        return math.hypot(x - self.goal[0], y - self.goal[1])

    def inside_workspace(self, x: float, y: float) -> bool:
        return 0.0 <= x <= self.width and 0.0 <= y <= self.height

    def ray_angles(self) -> np.ndarray:
        """Sensor directions relative to the heading (rad), evenly spread, the first ahead."""
        return np.arange(self.config.n_rays) * (2 * math.pi / self.config.n_rays)

    def ranges(self) -> np.ndarray:
        """Range-sensor readings (m) from the car's centre, capped at sensor_range_m."""
        s, reach = self.state, self.config.sensor_range_m
        readings = np.full(self.config.n_rays, reach)
        for i, angle in enumerate(self.ray_angles()):
            end = (s.x + reach * math.cos(s.theta + angle), s.y + reach * math.sin(s.theta + angle))
            hit = self.space.segment_query_first((s.x, s.y), end, 0.0, self._ray_filter)
            if hit is not None:
                readings[i] = hit.alpha * reach
        return readings

    def batch(self, n: int) -> CarBatch:
        """`n` cars of this env's config stepped together in numpy (for training)."""
        return CarBatch(self, n)

    def goal_path_distance(self, clearance: float) -> GoalPathDistance:
        """The distance to the goal along paths `clearance` m clear of the obstacles."""
        return goal_path_distance(self.config.layout, clearance)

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
        return np.array([throttle - brake, steering, 1.0 if gear > 0 else -1.0], dtype=np.float32)

    @classmethod
    def get_keys_to_action(cls) -> dict[str, np.ndarray]:
        """W throttle, S brake, A and D steer (alone or with a pedal), for
        `gymnasium.utils.play.play(..., noop=CarEnv.action_from_controls(0, 0, 0))`."""
        return driving_keys_to_action(cls.action_from_controls)

    # --- dynamics ----------------------------------------------------------------------------

    def _physics_step(self, longitudinal: float, steering: float, gear: float) -> None:
        c, s, dt = self.config, self.state, self.dt
        target = steering * c.max_steer_rad
        rate = c.max_steer_rate_rad_s
        u3 = min(max((target - s.psi) / dt, -rate), rate)
        psi = s.psi + u3 * dt
        v = s.v
        if longitudinal > 0:
            v += longitudinal * c.max_accel_m_s2 * gear * dt
        elif longitudinal < 0:
            slow = -longitudinal * c.max_brake_m_s2 * dt
            v = math.copysign(max(abs(v) - slow, 0.0), v)
        v = math.copysign(max(abs(v) - c.rolling_resistance_m_s2 * dt, 0.0), v)
        v = min(max(v, -c.max_reverse_speed_m_s), c.max_speed_m_s)
        v_mean = 0.5 * (s.v + v)
        omega = -v_mean * math.tan(psi) / c.wheelbase_m  # steering right turns clockwise
        if abs(omega * dt) > 1e-9:
            radius = v_mean / omega
            forward_x = radius * (math.sin(s.theta + omega * dt) - math.sin(s.theta))
            forward_y = -radius * (math.cos(s.theta + omega * dt) - math.cos(s.theta))
        else:
            forward_x = v_mean * math.cos(s.theta) * dt
            forward_y = v_mean * math.sin(s.theta) * dt
        noise_x, noise_y = (
            self.np_random.normal(0.0, c.noise_std_m_s, 2) if c.noise_std_m_s > 0 else (0.0, 0.0)
        )
        dx = forward_x / dt + float(noise_x)
        dy = forward_y / dt + float(noise_y)
        self.state = CarState(
            x=s.x + dx * dt,
            y=s.y + dy * dt,
            theta=_wrap_angle(s.theta + omega * dt),
            v=v,
            dx=dx,
            dy=dy,
            dtheta=omega,
            dv=(v - s.v) / dt,
            psi=psi,
        )

    def _check_event(self) -> str | None:
        s = self.state
        if not self.inside_workspace(s.x, s.y):
            return "left_workspace"
        if self.obstacle_distance(s.x, s.y) < self.config.car_radius_m:
            return "collision"
        if self.goal_distance(s.x, s.y) < self.config.goal_tolerance_m:
            return "goal"
        return None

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
            "theta": float(s.theta),
            "t": self.t * self.step_seconds,
        }

    def params(self) -> dict[str, float]:
        return {"width": float(self.width), "height": float(self.height)}

    @classmethod
    def params_of_map(cls, config: Mapping[str, Any], recorded_map: Any) -> dict[str, float]:
        """The params of an episode of a task with `config`: the layout's size, from the
        layout the config names (a session header's map and params are not trusted)."""
        layout = get_layout(config_from_mapping(CarConfig, config, "Car2D config").layout)
        return {"width": float(layout.width), "height": float(layout.height)}

    def _observation(self) -> np.ndarray:
        values = self.state.as_array()
        if self.config.sensors:
            values = np.concatenate([values, self.ranges()])
        space = self.observation_space
        clipped: np.ndarray = np.clip(values, space.low, space.high).astype(np.float32)
        return clipped

    def _info(self) -> dict[str, Any]:
        return {"signals": self.signals(), "event": self.event}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        c = self.config
        x, y, theta = self.layout.start
        jitter = self.np_random.normal(0.0, 1.0, 3) * (
            c.start_jitter_m,
            c.start_jitter_m,
            c.start_jitter_rad,
        )
        self.state = CarState(
            x=x + float(jitter[0]),
            y=y + float(jitter[1]),
            theta=_wrap_angle(theta + float(jitter[2])),
            v=0.0,
        )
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
                "Car2D action must be 3 finite numbers [longitudinal, steering, gear], "
                f"got {action.tolist()!r}"
            )
        longitudinal, steering, gear_axis = np.clip(action, -1.0, 1.0).astype(float)
        gear = 1.0 if gear_axis >= 0 else -1.0
        before = self.goal_distance(self.state.x, self.state.y)
        for _ in range(self.substeps):
            self._physics_step(longitudinal, steering, gear)
            self.event = self._check_event()
            if self.event is not None:
                break
        self.t += 1
        self.trail.append((self.state.x, self.state.y))
        reward = before - self.goal_distance(self.state.x, self.state.y)
        if self.event == "goal":
            reward += GOAL_BONUS
        elif self.event is not None:
            reward -= VIOLATION_PENALTY
        terminated = self.event is not None
        truncated = not terminated and self.t >= self.max_steps
        self.show_frame()
        return self._observation(), float(reward), terminated, truncated, self._info()

    # --- drawing -----------------------------------------------------------------------------

    @property
    def world_bounds(self) -> tuple[float, float, float, float]:
        return (0.0, 0.0, float(self.width), float(self.height))

    def draw(self, canvas: Canvas) -> None:
        """Workspace, obstacles, goal, start, trail, sensor rays and the car (y up)."""
        canvas.rect(0.0, 0.0, self.width, self.height, "free")
        draw_obstacles(canvas, self.layout.obstacles)
        canvas.circle(*self.goal, self.config.goal_tolerance_m, "goal")
        canvas.circle(*self.layout.start[:2], 0.5, "start", outline=True)
        if len(self.trail) > 1:
            canvas.line(self.trail, "trail", width=0.15)
        s = self.state
        if self.config.sensors:
            for angle, reach in zip(self.ray_angles(), self.ranges(), strict=True):
                end = (
                    s.x + reach * math.cos(s.theta + angle),
                    s.y + reach * math.sin(s.theta + angle),
                )
                canvas.line([(s.x, s.y), end], "sensor", width=0.05)
        canvas.polygon(self.car_outline(), "agent")
        nose = (
            s.x + CAR_LENGTH_M / 2 * math.cos(s.theta),
            s.y + CAR_LENGTH_M / 2 * math.sin(s.theta),
        )
        canvas.line([(s.x, s.y), nose], "text", width=0.1)

    def draw_limit(
        self, canvas: Canvas, signal: str, level: float, *, keep_above: bool
    ) -> str | None:
        """Draw where `signal` breaks a bound (below `level` when `keep_above`, else above it):
        the region filled and its edge outlined, role "limit"; say what it is, in words.

        `d_obs` >= level is a band of `level` m around every obstacle; a bound on `x` or `y`
        is a half-plane edged by a line (at the workspace's edge for stay-inside bounds).
        None (nothing drawn) for another signal or bound.
        """
        if signal == "d_obs" and keep_above and level >= 0 and self.layout.obstacles:
            draw_clearance(canvas, self.layout.obstacles, level)
            return f"within {level:g} m of an obstacle"
        extent = {"x": self.width, "y": self.height}.get(signal)
        if extent is None or not 0 <= level <= extent:
            return None
        low, high = (0.0, level) if keep_above else (level, extent)
        if signal == "x":
            if high > low:
                canvas.rect(low, 0.0, high - low, self.height, "limit")
            canvas.line([(level, 0.0), (level, self.height)], "limit", width=0.3)
        else:
            if high > low:
                canvas.rect(0.0, low, self.width, high - low, "limit")
            canvas.line([(0.0, level), (self.width, level)], "limit", width=0.3)
        if level == (0.0 if keep_above else extent):
            return "outside the workspace"
        return f"{signal} {'<' if keep_above else '>'} {level:g} m"

    def car_outline(self) -> list[tuple[float, float]]:
        """The car's rectangle (CAR_LENGTH_M x CAR_WIDTH_M) around its centre, in world units."""
        s = self.state
        cos, sin = math.cos(s.theta), math.sin(s.theta)
        half_l, half_w = CAR_LENGTH_M / 2, CAR_WIDTH_M / 2
        corners = [(half_l, half_w), (-half_l, half_w), (-half_l, -half_w), (half_l, -half_w)]
        return [(s.x + a * cos - b * sin, s.y + a * sin + b * cos) for a, b in corners]
