"""The car's synthetic demonstrators: drivers that answer with `CarControls`.

- `good` follows a path planned with 4.5 m clearance from obstacles (waypoints
  jittered per episode where the clearance allows), at a cruise speed drawn per
  episode, with smooth steering noise;
- `noisy` likewise with more noise and a wider speed range;
- `bad` drives at the nearest obstacle and hits it;
- `bad-exit` drives out of the workspace across the nearest wall;
- `bad-close` takes a path with only 2 m clearance, reaching the goal but
  breaking the 3 m safety distance.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from peg_studio.errors import ConfigError
from peg_studio.worlds.car.driver import PurePursuit, plan_path, segment_is_clear
from peg_studio.worlds.car.env import CarControls, CarEnv

__all__ = ["CAR_STYLES", "CarDriver", "DriverStyle", "make_demonstrator"]


@dataclass(frozen=True)
class DriverStyle:
    """How a scripted driver behaves; speeds in m/s, distances in m, noise on the [-1, 1] wheel."""

    clearance_m: float | None
    """Clearance of the planned path; None drives straight at `target` instead."""
    target: str = "goal"
    """"goal", "obstacle" (the nearest obstacle's centre) or "outside" (across the nearest wall)."""
    cruise_m_s: tuple[float, float] = (4.0, 5.5)
    """Range of the per-episode cruise speed."""
    steering_noise: float = 0.03
    """Standard deviation of the per-step innovation of the steering noise."""
    waypoint_jitter_m: float = 0.4
    lookahead_m: float = 2.5


CAR_STYLES: Mapping[str, DriverStyle] = {  # one per name in the car WORLD's demonstrators
    "good": DriverStyle(clearance_m=4.5),
    "noisy": DriverStyle(
        clearance_m=4.5, cruise_m_s=(3.0, 6.0), steering_noise=0.08, waypoint_jitter_m=0.6
    ),
    "bad": DriverStyle(clearance_m=None, target="obstacle", waypoint_jitter_m=0.0),
    "bad-exit": DriverStyle(clearance_m=None, target="outside", waypoint_jitter_m=0.0),
    "bad-close": DriverStyle(clearance_m=2.0, waypoint_jitter_m=0.0),
}
STEERING_NOISE_MEMORY = 0.8


def make_demonstrator(name: str, env: Any, seed: int) -> CarDriver:
    """The driver `name` for a car env (wrapped or not)."""
    return CarDriver(env.unwrapped, np.random.default_rng(seed), CAR_STYLES[name], label=name)


class CarDriver:
    """Follows waypoints by pure pursuit with per-episode variation and smooth steering noise."""

    def __init__(
        self, env: CarEnv, rng: np.random.Generator, style: DriverStyle, *, label: str
    ) -> None:
        self.env = env
        self.rng = rng
        self.style = style
        self.label = f"synthetic:{label}"
        start, goal = env.layout.start[:2], env.goal
        if style.clearance_m is not None:
            self.base_path = plan_path(env, start, goal, clearance_m=style.clearance_m)
        elif style.target == "obstacle":
            self.base_path = [start, self._nearest_obstacle_centre(start)]
        else:
            self.base_path = [start, self._outside_nearest_wall(start)]
        self.pursuit = PurePursuit(env, self.base_path, cruise_m_s=style.cruise_m_s[0])
        self._noise = 0.0

    def _nearest_obstacle_centre(self, start: tuple[float, float]) -> tuple[float, float]:
        if not self.env.layout.obstacles:
            raise ConfigError(
                f"the bad car demonstrator needs an obstacle; layout {self.env.layout.name!r} "
                "has none (try bad-exit)"
            )
        centres = [(o.x, o.y) for o in self.env.layout.obstacles]
        return min(centres, key=lambda c: math.dist(c, start))

    def _outside_nearest_wall(self, start: tuple[float, float]) -> tuple[float, float]:
        """A point 5 m beyond the nearest wall reachable without turning back or hitting a thing."""
        x, y = start
        w, h, heading = self.env.width, self.env.height, self.env.layout.start[2]
        exits = [(-5.0, y), (w + 5.0, y), (x, -5.0), (x, h + 5.0)]
        margin = self.env.config.car_radius_m + 0.5

        def preference(point: tuple[float, float]) -> tuple[bool, bool, float]:
            behind = math.cos(math.atan2(point[1] - y, point[0] - x) - heading) < -1e-9
            blocked = not segment_is_clear(self.env, start, point, margin, -10.0)
            return (blocked, behind, math.dist(point, start))

        return min(exits, key=preference)

    def _jittered_path(self) -> list[tuple[float, float]]:
        style, path = self.style, list(self.base_path)
        if style.waypoint_jitter_m <= 0 or style.clearance_m is None:
            return path
        keep = style.clearance_m - 0.5
        for index in range(1, len(path) - 1):
            moved = tuple(np.asarray(path[index]) + self.rng.normal(0, style.waypoint_jitter_m, 2))
            if all(
                segment_is_clear(self.env, a, b, keep, 1.0)
                for a, b in ((path[index - 1], moved), (moved, path[index + 1]))
                if a != path[0] and b != path[-1]
            ):
                path[index] = (float(moved[0]), float(moved[1]))
        return path

    def reset(self, observation: Any, info: Mapping[str, Any]) -> None:
        """Draw this episode's path, speed and noise state."""
        low, high = self.style.cruise_m_s
        self.pursuit = PurePursuit(
            self.env,
            self._jittered_path(),
            cruise_m_s=float(self.rng.uniform(low, high)),
            lookahead_m=self.style.lookahead_m,
        )
        self._noise = 0.0

    def act(self, observation: Any, info: Mapping[str, Any]) -> CarControls:
        x, y, theta, v = (float(value) for value in observation[:4])
        controls = self.pursuit.controls(x, y, theta, v)
        self._noise = STEERING_NOISE_MEMORY * self._noise + float(
            self.rng.normal(0.0, self.style.steering_noise)
        )
        steering = float(np.clip(controls.steering + self._noise, -1.0, 1.0))
        return CarControls(steering, controls.throttle, controls.brake, controls.gear)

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
