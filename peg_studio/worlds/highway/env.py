"""A multi-lane highway with traffic, on highway-env, as a gymnasium env.

Id `peg_studio/Highway-v0`: the analog of the paper's CARLA highway study.
highway-env supplies the road (its `RoadNetwork` of `StraightLane` and
`CircularLane` sections, `road.py`), the traffic (`IDMVehicle`: IDM car
following and MOBIL lane changes) and the ego car's kinematics (its `Vehicle`,
a kinematic bicycle model driven by acceleration and front-wheel angle). This
env owns the road, spawns the traffic from its seeded generator and steps the
simulation itself: each env step holds the controls for `sim_hz / control_hz`
simulation steps of `1 / sim_hz` s.

Coordinates are highway-env's: x along the road's first section, y to the
driver's right (drawn with y down), headings growing clockwise; lane 0 is the
leftmost. Steering follows the project's convention, **positive is the
driver's right**, which is highway-env's sign too.

Action: Box([-1, 1]^2), float32, `[longitudinal, steering]`: longitudinal > 0
is throttle (`max_accel_m_s2` at full), < 0 the brake (`max_brake_m_s2` at full,
never reversing); with neither pedal the car coasts down at `coast_decel_m_s2`;
steering is the commanded front-wheel angle as a fraction of `max_steer_rad`,
reached at most at `max_steer_rate_rad_s`. `action_from_controls(steering,
throttle, brake, gear)` builds it from a person's controls (a highway has no
reverse: the gear is checked and otherwise ignored).

Observation: Box float32, each value scaled to about [-1, 1] (`OBSERVATION`):
the offset from the lane centre, the heading error, the lane's heading change
over the next 30 m (a curve coming), the speed, the steering angle, the gap to
the lead vehicle and its closing speed, and the lane index.

Signals: `d_lane` (|offset| from the centre of the ego's lane, m: highway-env's
lateral lane coordinate), `v` (m/s), `d_lead` (bumper-to-bumper gap to the
vehicle directly ahead in the same lane, highway-env's `neighbour_vehicles`, m;
`sensor_range_m` when there is none in range), `safety_flag` (1 when
d_lead < d_safe, else 0), `lane` (index, 0 leftmost), `heading_error`
(heading minus the lane's, rad, positive to the right), `t` (s). Params:
`d_safe`, `v_min`, `v_max` (the speed limits, m/s), `lane_tolerance` (m).

Episodes terminate on a collision (highway-env's), on leaving the road and at
its end, with `info["event"]` "collision", "left_road" or "end_of_road"; they
are truncated after max_steps. Reward: metres driven along the road.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from peg_studio.errors import ConfigError
from peg_studio.sim.canvas import Canvas
from peg_studio.sim.config import config_from_mapping
from peg_studio.sim.render import CanvasRendering, driving_keys_to_action, render_metadata
from peg_studio.sim.signals import Signal
from peg_studio.worlds.highway.road import (
    RoadLayout,
    build_network,
    get_road,
    highway_env_modules,
    node,
)

__all__ = ["MPH", "HighwayConfig", "HighwayEnv"]

MPH = 0.44704
"""One mile per hour in m/s."""
SIGNALS = {
    "d_lane": Signal("m"),
    "v": Signal("m/s"),
    "safety_flag": Signal("flag", "integer"),
    "d_lead": Signal("m"),
    "lane": Signal("lane", "integer"),
    "heading_error": Signal("rad"),
    "t": Signal("s"),
}
PARAMS = ("d_safe", "v_min", "v_max", "lane_tolerance")
OBSERVATION = (
    "offset",
    "heading_error",
    "curve_ahead",
    "v",
    "steering",
    "d_lead",
    "closing_speed",
    "lane",
)
"""The observation's values in order (see the module doc)."""
CURVE_LOOKAHEAD_M = 30.0
EGO_LENGTH_M, EGO_WIDTH_M = 4.8, 2.1
VIEW_BEHIND_M, VIEW_AHEAD_M, VIEW_SIDE_M = 15.0, 65.0, 12.0
"""The drawn window around the ego: the camera follows it (see `draw`)."""
START_M, TRAFFIC_AHEAD_M, END_MARGIN_M = 50.0, 250.0, 90.0
"""The ego starts START_M along the road; traffic spawns from the road's start to TRAFFIC_AHEAD_M
beyond the ego; the episode ends END_MARGIN_M before the road does."""
DASH_M, DASH_GAP_M = 3.0, 9.0
"""Lane markings: dashes of 3 m every 12 m, as on US highways."""


@dataclass(frozen=True)
class HighwayConfig:
    """Highway settings; a task file's `env_config` table holds these keys."""

    road: str = "curvy"
    """The road's layout (`peg_studio.worlds.highway.road.ROADS`)."""
    lane_width_m: float = 3.66
    """Lane width (m): the paper's US lane of 12 ft."""
    sim_hz: float = 20.0
    """Simulation steps per second (ego and traffic)."""
    control_hz: float = 10.0
    """Env steps (decisions, recorded samples) per second; sim_hz must be a whole multiple."""
    start_lane: int = -1
    """The ego's lane at reset; -1 draws one per episode."""
    start_speed_m_s: float = 25.0
    """The ego's speed at reset (m/s)."""
    vehicles: int = 6
    """Traffic vehicles at reset, one of them directly ahead of the ego."""
    traffic_speed_m_s: tuple[float, float] = (20.0, 25.0)
    """Range of the traffic's desired speeds (m/s)."""
    lead_gap_m: tuple[float, float] = (60.0, 90.0)
    """Range of the gap to the vehicle spawned ahead of the ego in its lane (m)."""
    speed_limit_mph: float = 65.0
    """The upper speed limit, param `v_max` (in m/s)."""
    min_speed_mph: float = 0.0
    """The lower speed limit, param `v_min` (in m/s)."""
    d_safe_m: float = 15.0
    """The safe distance to the lead vehicle, param `d_safe` (m)."""
    lane_tolerance_m: float = 0.3048
    """How far from the lane centre still counts as keeping it, param `lane_tolerance` (m)."""
    max_steer_rad: float = 0.05
    """Largest front-wheel angle either way (rad); at 30 m/s full lock turns a 100 m circle."""
    max_steer_rate_rad_s: float = 0.25
    """Fastest change of the front-wheel angle (rad/s)."""
    max_accel_m_s2: float = 3.0
    max_brake_m_s2: float = 7.0
    coast_decel_m_s2: float = 0.3
    """Deceleration with neither pedal pressed (m/s^2)."""
    max_speed_m_s: float = 40.0
    sensor_range_m: float = 150.0
    """The farthest lead vehicle seen (m); d_lead is this when none is nearer."""
    max_steps: int = 300
    """Env steps after which an episode is truncated."""

    def validate(self, prefix: str = "") -> None:
        """Range checks that the types alone do not express."""
        road = get_road(self.road)
        positive = (
            "lane_width_m",
            "sim_hz",
            "control_hz",
            "start_speed_m_s",
            "speed_limit_mph",
            "d_safe_m",
            "lane_tolerance_m",
            "max_steer_rad",
            "max_steer_rate_rad_s",
            "max_accel_m_s2",
            "max_brake_m_s2",
            "max_speed_m_s",
            "sensor_range_m",
        )
        for name in positive:
            if not getattr(self, name) > 0:
                raise ConfigError(f"{prefix}{name} must be > 0, got {getattr(self, name)}")
        if self.coast_decel_m_s2 < 0 or self.min_speed_mph < 0:
            raise ConfigError(f"{prefix}coast_decel_m_s2 and min_speed_mph must be >= 0")
        ratio = self.sim_hz / self.control_hz
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ConfigError(
                f"{prefix}sim_hz ({self.sim_hz}) must be a whole multiple of control_hz "
                f"({self.control_hz})"
            )
        if not -1 <= self.start_lane < road.lanes:
            raise ConfigError(
                f"{prefix}start_lane must be -1 (drawn) or 0..{road.lanes - 1}, "
                f"got {self.start_lane}"
            )
        for name in ("traffic_speed_m_s", "lead_gap_m"):
            low, high = getattr(self, name)
            if not 0 < low <= high:
                raise ConfigError(f"{prefix}{name} must be [low, high] with 0 < low <= high")
        if self.vehicles < 1 or self.max_steps < 1:
            raise ConfigError(f"{prefix}vehicles and max_steps must be at least 1")


@dataclass(frozen=True)
class HighwayControls:
    """A person's (or a demonstrator's) controls: steering [-1, 1] (+1 full right), pedals [0, 1],
    gear +-1 (no reverse on a highway: only checked)."""

    steering: float
    throttle: float
    brake: float
    gear: int = 1

    def __iter__(self) -> Any:
        return iter((self.steering, self.throttle, self.brake, self.gear))


@dataclass(frozen=True)
class Lead:
    """The vehicle directly ahead in the ego's lane, as highway-env finds it."""

    vehicle: Any
    gap_m: float
    """Bumper to bumper along the ego's lane (m)."""


def _wrap_angle(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


class HighwayEnv(CanvasRendering, gym.Env):
    """The highway; keyword arguments are HighwayConfig fields (see the module doc)."""

    metadata: ClassVar[dict[str, Any]] = render_metadata(fps=10)  # type: ignore[misc]
    CONFIG = HighwayConfig
    SIGNALS = SIGNALS
    PARAMS = PARAMS
    world_y_up = False
    """Drawing: y grows to the driver's right, downward on screen (highway-env's frame)."""

    def __init__(self, render_mode: str | None = None, **config: Any) -> None:
        self.set_render_mode(render_mode)
        self.config = config_from_mapping(HighwayConfig, config, "Highway config")
        self.layout: RoadLayout = get_road(self.config.road)
        self.v_max = self.config.speed_limit_mph * MPH
        self.v_min = self.config.min_speed_mph * MPH
        self.dt = 1.0 / self.config.sim_hz
        self.substeps = round(self.config.sim_hz / self.config.control_hz)
        self.step_seconds = self.dt * self.substeps
        self.max_steps = self.config.max_steps
        self._he = highway_env_modules()
        self.network = build_network(self.layout, self.config.lane_width_m, self.v_max)
        self._section_starts = self._section_offsets()
        self.road_length_m = self._section_starts[-1]
        self._ego_class = type(
            "EgoVehicle",
            (self._he.kinematics.Vehicle,),
            {"LENGTH": EGO_LENGTH_M, "WIDTH": EGO_WIDTH_M, "MAX_SPEED": self.config.max_speed_m_s},
        )
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = spaces.Box(-1.5, 1.5, shape=(len(OBSERVATION),), dtype=np.float32)
        self.road: Any = None
        self.ego: Any = None
        self.steer_rad = 0.0
        self.t = 0
        self.event: str | None = None
        self._lead: Lead | None = None

    # --- road --------------------------------------------------------------------------------

    def _section_offsets(self) -> list[float]:
        """Distance along lane 0 at the start of each section, and the road's length last."""
        offsets = [0.0]
        for index in range(len(self.layout.sections)):
            lane = self.network.get_lane((node(index), node(index + 1), 0))
            offsets.append(offsets[-1] + float(lane.length))
        return offsets

    def lane_at(self, distance_m: float, lane_id: int) -> tuple[Any, float]:
        """The lane `lane_id` of the section `distance_m` along the road, and the longitudinal
        coordinate there (scaled to the lane's own length on curves)."""
        index = len(self._section_starts) - 2
        for i in range(len(self._section_starts) - 1):
            if distance_m < self._section_starts[i + 1]:
                index = i
                break
        lane = self.network.get_lane((node(index), node(index + 1), lane_id))
        reference = self.network.get_lane((node(index), node(index + 1), 0))
        along = (distance_m - self._section_starts[index]) * lane.length / reference.length
        return lane, float(along)

    def distance_along(self, vehicle: Any) -> float:
        """How far along the road `vehicle` is (m, measured along lane 0)."""
        index = int(vehicle.lane_index[0][1:])
        along, _ = vehicle.lane.local_coordinates(vehicle.position)
        reference = self.network.get_lane((node(index), node(index + 1), 0))
        scale = float(reference.length) / float(vehicle.lane.length)
        return self._section_starts[index] + float(along) * scale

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
        return np.array([throttle - brake, steering], dtype=np.float32)

    @classmethod
    def get_keys_to_action(cls) -> dict[str, np.ndarray]:
        """W throttle, S brake, A and D steer, for `gymnasium.utils.play`."""
        return driving_keys_to_action(cls.action_from_controls)

    def _ego_acceleration(self, longitudinal: float) -> float:
        c, v = self.config, float(self.ego.speed)
        if longitudinal > 0:
            accel = longitudinal * c.max_accel_m_s2
        else:
            accel = longitudinal * c.max_brake_m_s2 - c.coast_decel_m_s2
        accel = max(accel, -v / self.dt)  # brakes stop the car, never reverse it
        return min(accel, (c.max_speed_m_s - v) / self.dt)

    # --- gymnasium API -----------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        c, rng = self.config, self.np_random
        he = self._he
        traffic_seed = int(rng.integers(2**31 - 1))
        self.road = he.road.Road(
            network=self.network,
            np_random=np.random.RandomState(traffic_seed),
            record_history=False,
            neighbour_vehicles_connected_lanes=True,
        )
        lanes = self.layout.lanes
        start_lane = int(rng.integers(lanes)) if c.start_lane < 0 else c.start_lane
        start_m = START_M
        lane, along = self.lane_at(start_m, start_lane)
        self.ego = self._ego_class(
            self.road, lane.position(along, 0.0), lane.heading_at(along), c.start_speed_m_s
        )
        self.road.vehicles.append(self.ego)
        self._spawn_traffic(start_m, start_lane)
        self.steer_rad = 0.0
        self.t = 0
        self.event = None
        self._lead = self.find_lead()
        info = self._info()
        info["params"] = self.params()
        self.show_frame()
        return self._observation(), info

    def _spawn_traffic(self, ego_m: float, ego_lane: int) -> None:
        """The lead vehicle ahead of the ego in its lane, the rest spread over every lane
        ahead and behind, at least 30 m apart in a lane, at their desired speeds."""
        c, rng = self.config, self.np_random
        taken: dict[int, list[float]] = {lane: [ego_m] for lane in range(self.layout.lanes)}
        low, high = c.traffic_speed_m_s
        placements = [(ego_lane, ego_m + EGO_LENGTH_M + float(rng.uniform(*c.lead_gap_m)), False)]
        attempts = 0
        while len(placements) < c.vehicles and attempts < 100 * c.vehicles:
            attempts += 1
            lane_id = int(rng.integers(self.layout.lanes))
            distance = ego_m + float(rng.uniform(-START_M, TRAFFIC_AHEAD_M))
            if all(abs(distance - other) >= 30.0 for other in taken[lane_id]) and (
                lane_id != ego_lane or distance > placements[0][1] + 30.0
            ):
                taken[lane_id].append(distance)
                placements.append((lane_id, distance, True))
        for lane_id, distance, changes_lanes in placements:
            lane, along = self.lane_at(distance, lane_id)
            speed = float(rng.uniform(low, high))
            vehicle = self._he.behavior.IDMVehicle(
                self.road,
                lane.position(along, 0.0),
                heading=lane.heading_at(along),
                speed=speed,
                target_speed=speed,
                enable_lane_change=changes_lanes,
            )
            vehicle.randomize_behavior()
            self.road.vehicles.append(vehicle)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        action = np.asarray(action, dtype=np.float32)
        if action.shape != self.action_space.shape or not np.all(np.isfinite(action)):
            raise ConfigError(
                "Highway action must be 2 finite numbers [longitudinal, steering], "
                f"got {action.tolist()!r}"
            )
        longitudinal, steering = np.clip(action, -1.0, 1.0).astype(float)
        c = self.config
        before = self.distance_along(self.ego)
        for _ in range(self.substeps):
            target = steering * c.max_steer_rad
            change = c.max_steer_rate_rad_s * self.dt
            self.steer_rad += min(max(target - self.steer_rad, -change), change)
            self.road.act()
            self.ego.act(
                {"steering": self.steer_rad, "acceleration": self._ego_acceleration(longitudinal)}
            )
            self.road.step(self.dt)
            self.event = self._check_event()
            if self.event is not None:
                break
        self.t += 1
        self._lead = self.find_lead()
        reward = self.distance_along(self.ego) - before
        terminated = self.event is not None
        truncated = not terminated and self.t >= self.max_steps
        self.show_frame()
        return self._observation(), float(reward), terminated, truncated, self._info()

    def _check_event(self) -> str | None:
        if self.ego.crashed:
            return "collision"
        _, lateral = self.ego.lane.local_coordinates(self.ego.position)
        if abs(lateral) > self.config.lane_width_m / 2 + EGO_WIDTH_M / 2:
            return "left_road"
        if self.distance_along(self.ego) >= self.road_length_m - END_MARGIN_M:
            return "end_of_road"
        return None

    def find_lead(self) -> Lead | None:
        """The vehicle directly ahead in the ego's lane within sensor range (highway-env's
        `neighbour_vehicles`), with its bumper-to-bumper gap."""
        front, _ = self.road.neighbour_vehicles(self.ego, self.ego.lane_index)
        if front is None:
            return None
        gap = float(self.ego.lane_distance_to(front)) - (EGO_LENGTH_M + front.LENGTH) / 2
        return Lead(front, gap) if gap < self.config.sensor_range_m else None

    def lane_offset(self) -> float:
        """The ego's signed offset from its lane's centre (m, positive to the right)."""
        _, lateral = self.ego.lane.local_coordinates(self.ego.position)
        return float(lateral)

    def heading_error(self) -> float:
        along, _ = self.ego.lane.local_coordinates(self.ego.position)
        return _wrap_angle(float(self.ego.heading) - float(self.ego.lane.heading_at(along)))

    def curve_ahead(self) -> float:
        """How much the ego's lane turns over the next CURVE_LOOKAHEAD_M (rad, + right)."""
        here = self.distance_along(self.ego)
        lane_id = self.ego.lane_index[2]
        now_lane, now = self.lane_at(here, lane_id)
        ahead_lane, ahead = self.lane_at(here + CURVE_LOOKAHEAD_M, lane_id)
        return _wrap_angle(float(ahead_lane.heading_at(ahead)) - float(now_lane.heading_at(now)))

    def signals(self) -> dict[str, float]:
        """The STL signals of the current state (see the module doc)."""
        gap = self._lead.gap_m if self._lead is not None else self.config.sensor_range_m
        return {
            "d_lane": abs(self.lane_offset()),
            "v": float(self.ego.speed),
            "safety_flag": 1.0 if gap < self.config.d_safe_m else 0.0,
            "d_lead": gap,
            "lane": float(self.ego.lane_index[2]),
            "heading_error": self.heading_error(),
            "t": self.t * self.step_seconds,
        }

    def params(self) -> dict[str, float]:
        return {
            "d_safe": self.config.d_safe_m,
            "v_min": self.v_min,
            "v_max": self.v_max,
            "lane_tolerance": self.config.lane_tolerance_m,
        }

    @classmethod
    def params_of_map(cls, config: Mapping[str, Any], recorded_map: Any) -> dict[str, float]:
        """The params of an episode of a task with `config` (from the config alone)."""
        c = config_from_mapping(HighwayConfig, config, "Highway config")
        return {
            "d_safe": c.d_safe_m,
            "v_min": c.min_speed_mph * MPH,
            "v_max": c.speed_limit_mph * MPH,
            "lane_tolerance": c.lane_tolerance_m,
        }

    def hud_readings(self) -> tuple[tuple[str, str], ...]:
        """What Record's HUD shows the driver: the speedometer in mph, the lane offset
        (+ right) and the gap to the lead vehicle."""
        lead = self._lead
        return (
            ("Speed", f"{float(self.ego.speed) / MPH:3.0f} mph"),
            ("Lane", f"{self.lane_offset():+.2f} m"),
            ("Lead", f"{lead.gap_m:.0f} m" if lead is not None else "none"),
        )

    def _observation(self) -> np.ndarray:
        c = self.config
        lead = self._lead
        gap = lead.gap_m if lead is not None else c.sensor_range_m
        closing = float(self.ego.speed - lead.vehicle.speed) if lead is not None else 0.0
        values = [
            self.lane_offset() / (c.lane_width_m / 2),
            self.heading_error() / 0.2,
            self.curve_ahead() / 0.05,
            float(self.ego.speed) / self.v_max - 1.0,
            self.steer_rad / c.max_steer_rad,
            gap / c.sensor_range_m * 2.0 - 1.0,
            closing / 10.0,
            self.ego.lane_index[2] / max(self.layout.lanes - 1, 1) * 2.0 - 1.0,
        ]
        clipped: np.ndarray = np.clip(np.array(values), -1.5, 1.5).astype(np.float32)
        return clipped

    def _info(self) -> dict[str, Any]:
        return {"signals": self.signals(), "event": self.event}

    # --- drawing -----------------------------------------------------------------------------

    @property
    def world_bounds(self) -> tuple[float, float, float, float]:
        """The window the camera shows, in coordinates relative to the ego (see `draw`)."""
        return (-VIEW_BEHIND_M, -VIEW_SIDE_M, VIEW_AHEAD_M, VIEW_SIDE_M)

    def draw(self, canvas: Canvas) -> None:
        """The road around the ego, drawn relative to it so that the camera follows it: the
        safe-distance zone ahead, the road's edges and lane markings, the traffic (the lead
        vehicle highlighted, red when closer than d_safe) and the ego, with y down."""
        xmin, ymin, xmax, ymax = self.world_bounds
        canvas.rect(xmin, ymin, xmax - xmin, ymax - ymin, "free")
        ox, oy = (float(v) for v in self.ego.position)
        here = self.distance_along(self.ego)
        span = np.arange(here + xmin - 10.0, here + xmax + 10.0, 2.0)

        def points(lane_id: int, lateral: float, distances: Any) -> list[tuple[float, float]]:
            result = []
            for distance in distances:
                lane, along = self.lane_at(float(distance), lane_id)
                x, y = lane.position(along, lateral)
                result.append((float(x) - ox, float(y) - oy))
            return result

        lane_id = self.ego.lane_index[2]
        zone_start = here + EGO_LENGTH_M / 2
        zone = np.linspace(zone_start, zone_start + self.config.d_safe_m, 6)
        half = self.config.lane_width_m / 2
        canvas.polygon(
            points(lane_id, -half, zone) + points(lane_id, half, zone[::-1]), "sensor", outline=True
        )
        lanes = self.layout.lanes
        left_edge = points(0, -half, span)
        right_edge = points(lanes - 1, half, span)
        far = VIEW_SIDE_M * 3
        canvas.polygon(left_edge + points(0, -half - far, span[::-1]), "background")
        canvas.polygon(right_edge + points(lanes - 1, half + far, span[::-1]), "background")
        canvas.line(left_edge, "text", width=0.2)
        canvas.line(right_edge, "text", width=0.2)
        first_dash = (here + xmin) // (DASH_M + DASH_GAP_M) * (DASH_M + DASH_GAP_M)
        for boundary in range(1, lanes):
            for start in np.arange(first_dash, here + xmax, DASH_M + DASH_GAP_M):
                canvas.line(points(boundary, -half, (start, start + DASH_M)), "text", width=0.15)
        lead = self._lead.vehicle if self._lead is not None else None
        for vehicle in self.road.vehicles:
            if vehicle is self.ego:
                continue
            relative = vehicle.position - self.ego.position
            if not (xmin - 10 <= relative[0] <= xmax + 10 and abs(relative[1]) <= ymax + 10):
                continue
            outline = self._outline(vehicle, ox, oy)
            if vehicle is lead:
                close = self._lead is not None and self._lead.gap_m < self.config.d_safe_m
                canvas.polygon(outline, "limit" if close else "start")
            else:
                canvas.polygon(outline, "obstacle")
        canvas.polygon(self._outline(self.ego, ox, oy), "agent")
        nose = self.ego.position + EGO_LENGTH_M / 2 * self.ego.direction
        canvas.line([(0.0, 0.0), (float(nose[0]) - ox, float(nose[1]) - oy)], "text", width=0.2)

    @staticmethod
    def _outline(vehicle: Any, ox: float, oy: float) -> list[tuple[float, float]]:
        corners = vehicle.polygon()[:4]
        return [(float(x) - ox, float(y) - oy) for x, y in corners]
