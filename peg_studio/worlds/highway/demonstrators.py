"""The highway's synthetic demonstrators: drivers that answer with `HighwayControls`.

Each keeps its start lane with a linear lane-keeping law (curvature
feed-forward plus feedback on the offset and the heading error, a damped
second-order response) and holds a cruise speed, slowing behind the lead
vehicle to a gap of `gap_m` or `headway_s * v`, whichever is larger.

- `good` keeps the lane centre, drives under the limit and at least 30 m or
  2 s behind the lead;
- `tailgater` likewise, but closes to about 7 m behind the lead (under d_safe);
- `weaver` sways across its lane (about 0.6-0.75 m either way, never leaving it);
- `speeder` cruises at 71-78 mph, above the 65 mph limit, closing in on
  the lead before it slows to 25 m behind it;
- `noisy` is the good driver with noise on the wheel and a wider speed range.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from peg_studio.worlds.highway.env import EGO_LENGTH_M, MPH, HighwayControls, HighwayEnv

__all__ = ["HIGHWAY_STYLES", "DriverStyle", "HighwayDriver", "make_demonstrator"]


@dataclass(frozen=True)
class DriverStyle:
    """How a scripted driver behaves; speeds in m/s, distances in m."""

    cruise_m_s: tuple[float, float] = (24.0, 27.5)
    """Range of the per-episode cruise speed."""
    gap_m: float = 30.0
    headway_s: float = 2.0
    reacts_within_m: float = math.inf
    """A lead farther than this is ignored (the speeder closes in at its cruise speed)."""
    weave_m: tuple[float, float] = (0.0, 0.0)
    """Range of the per-episode amplitude of a sway across the lane (0: none)."""
    weave_period_s: tuple[float, float] = (5.0, 7.0)
    steering_noise_rad: float = 0.0
    """Standard deviation of the per-step innovation of the wheel-angle noise."""


HIGHWAY_STYLES: Mapping[str, DriverStyle] = {  # one per name in the highway WORLD's demonstrators
    "good": DriverStyle(),
    "tailgater": DriverStyle(cruise_m_s=(27.5, 28.5), gap_m=7.0, headway_s=0.0),
    "weaver": DriverStyle(weave_m=(0.6, 0.75)),
    "speeder": DriverStyle(
        cruise_m_s=(71.0 * MPH, 78.0 * MPH), gap_m=25.0, headway_s=0.0, reacts_within_m=40.0
    ),
    "noisy": DriverStyle(cruise_m_s=(22.0, 28.0), steering_noise_rad=0.0004),
}
NOISE_MEMORY = 0.9
LANE_BANDWIDTH_RAD_S, LANE_DAMPING = 1.2, 0.9
"""The lane-keeping law's natural frequency and damping ratio."""
GAP_GAIN, SPEED_MATCH_GAIN, CRUISE_GAIN = 0.4, 1.0, 0.6


def make_demonstrator(name: str, env: Any, seed: int) -> HighwayDriver:
    """The driver `name` for a highway env (wrapped or not)."""
    return HighwayDriver(
        env.unwrapped, np.random.default_rng(seed), HIGHWAY_STYLES[name], label=name
    )


class HighwayDriver:
    """Keeps its lane (or sways in it) and its speed and distance, with per-episode variation."""

    def __init__(
        self, env: HighwayEnv, rng: np.random.Generator, style: DriverStyle, *, label: str
    ) -> None:
        self.env = env
        self.rng = rng
        self.style = style
        self.label = f"synthetic:{label}"
        self.cruise_m_s = style.cruise_m_s[0]
        self.weave_m, self.weave_period_s, self.weave_phase = 0.0, 1.0, 0.0
        self._noise = 0.0

    def reset(self, observation: Any, info: Mapping[str, Any]) -> None:
        """Draw this episode's cruise speed, sway and noise state."""
        s = self.style
        self.cruise_m_s = float(self.rng.uniform(*s.cruise_m_s))
        self.weave_m = float(self.rng.uniform(*s.weave_m))
        self.weave_period_s = float(self.rng.uniform(*s.weave_period_s))
        self.weave_phase = float(self.rng.uniform(0.0, 2 * math.pi))
        self._noise = 0.0

    def _target_offset(self, t: float) -> float:
        return self.weave_m * math.sin(2 * math.pi * t / self.weave_period_s + self.weave_phase)

    def act(self, observation: Any, info: Mapping[str, Any]) -> HighwayControls:
        env, style = self.env, self.style
        config = env.config
        ego = env.ego
        v = max(float(ego.speed), 5.0)
        along, _ = ego.lane.local_coordinates(ego.position)
        curvature = _wrap(
            float(ego.lane.heading_at(along + 1.0)) - float(ego.lane.heading_at(along))
        )
        error = env.lane_offset() - self._target_offset(env.t * env.step_seconds)
        w = LANE_BANDWIDTH_RAD_S
        wheel = EGO_LENGTH_M * curvature + EGO_LENGTH_M / v**2 * (
            -2 * LANE_DAMPING * w * v * env.heading_error() - w * w * error
        )
        self._noise = (
            NOISE_MEMORY * self._noise + float(self.rng.normal(0.0, style.steering_noise_rad))
            if style.steering_noise_rad
            else 0.0
        )
        steering = float(np.clip((wheel + self._noise) / config.max_steer_rad, -1.0, 1.0))
        accel = CRUISE_GAIN * (self.cruise_m_s - float(ego.speed))
        lead = env.find_lead()
        if lead is not None and lead.gap_m < style.reacts_within_m:
            wanted = max(style.gap_m, style.headway_s * float(ego.speed))
            closing = float(lead.vehicle.speed) - float(ego.speed)
            accel = min(accel, GAP_GAIN * (lead.gap_m - wanted) + SPEED_MATCH_GAIN * closing)
        if accel >= 0:
            throttle = min((accel + config.coast_decel_m_s2) / config.max_accel_m_s2, 1.0)
            return HighwayControls(steering, max(throttle, 0.0), 0.0, 1)
        brake = (-accel - config.coast_decel_m_s2) / config.max_brake_m_s2
        return HighwayControls(steering, 0.0, float(np.clip(brake, 0.0, 1.0)), 1)

    def to_action(self, intent: HighwayControls) -> Any:
        return self.env.action_from_controls(*intent)

    def raw(self, intent: HighwayControls) -> dict[str, Any]:
        steering, throttle, brake, gear = intent
        return {
            "steering": float(steering),
            "throttle": float(throttle),
            "brake": float(brake),
            "gear": int(gear),
        }


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi
