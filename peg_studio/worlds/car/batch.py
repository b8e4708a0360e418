"""Many cars stepped at once in numpy: the `CarEnv` dynamics, vectorized for training.

The car's geometry is analytic (axis-aligned boxes, discs and the workspace
rectangle), so the signed obstacle distance needs no physics engine, and a
batch of cars advances in a few array operations per physics step instead of
a Python call per car. Car i draws its start jitter and process noise from its
own generator, seeded as a `CarEnv` would be, in the same order, so that car i
drives exactly the episode a `CarEnv` reset with the same seed would drive
(tests/worlds/car/test_car_batch.py checks this against the pymunk env over random
actions). Range sensors are not batched: `CarBatch` refuses a config with them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from peg_studio.errors import ConfigError
from peg_studio.worlds.car.layouts import BoxObstacle, CarLayout

if TYPE_CHECKING:
    from peg_studio.worlds.car.env import CarConfig, CarEnv

__all__ = ["EVENTS", "CarBatch", "obstacle_distances"]

Floats = NDArray[np.float64]
EVENTS = ("left_workspace", "collision", "goal")
"""The events that end a car's episode, in the order they are checked (the first wins)."""
NORMALS_BLOCK = 256
"""Standard normals drawn at once from a car's generator (a call per car per block, not per
physics step); they are the values successive draws would give, taken in the same order."""


def obstacle_distances(layout: CarLayout, x: Floats, y: Floats) -> Floats:
    """Signed distance (m) from each (x, y) to the nearest obstacle boundary of `layout`,
    negative inside; the workspace diagonal when it has no obstacle (as `CarEnv`)."""
    nearest = np.full(np.shape(x), math.hypot(layout.width, layout.height))
    for obstacle in layout.obstacles:
        if isinstance(obstacle, BoxObstacle):
            qx = np.abs(x - obstacle.x) - obstacle.width / 2
            qy = np.abs(y - obstacle.y) - obstacle.height / 2
            outside = np.hypot(np.maximum(qx, 0.0), np.maximum(qy, 0.0))
            distance = outside + np.minimum(np.maximum(qx, qy), 0.0)
        else:
            distance = np.hypot(x - obstacle.x, y - obstacle.y) - obstacle.radius
        nearest = np.minimum(nearest, distance)
    return nearest


class CarBatch:
    """`n` independent cars like `template` (a `CarEnv`, whose config, layout and spaces they
    share); `state` is (n, 9) in `STATE_FIELDS` order.

    `reset(indices, seeds)` starts the listed cars (a seed reseeds a car's generator, None
    continues it); `step(actions)` advances every car by one env step and returns each car's
    event code (0 while driving, else 1 + the index in `EVENTS`), as `CarEnv.step` would.
    """

    def __init__(self, template: CarEnv, n: int) -> None:
        if n < 1:
            raise ConfigError(f"a car batch needs at least 1 car, got {n}")
        if template.config.sensors:
            raise ConfigError(
                "batched cars have no range sensors; train a task with sensors = true on "
                "single envs"
            )
        self.config: CarConfig = template.config
        self.layout = template.layout
        self.width, self.height = float(template.width), float(template.height)
        self.goal = template.goal
        self.dt, self.substeps = template.dt, template.substeps
        self.step_seconds = template.step_seconds
        self.max_steps = template.max_steps
        self.observation_low = template.observation_space.low.astype(np.float64)
        self.observation_high = template.observation_space.high.astype(np.float64)
        self.n = n
        self.state = np.zeros((n, 9))
        self.t = np.zeros(n, dtype=np.int64)
        self._rngs = [np.random.default_rng() for _ in range(n)]
        self._normals = np.zeros((n, NORMALS_BLOCK))
        self._next_normal = np.full(n, NORMALS_BLOCK)

    def reset(self, indices: Sequence[int], seeds: Sequence[int | None]) -> None:
        c = self.config
        x, y, theta = self.layout.start
        for index, seed in zip(indices, seeds, strict=True):
            if seed is not None:
                self._rngs[index] = np.random.Generator(np.random.PCG64(seed))
                self._next_normal[index] = NORMALS_BLOCK  # the old generator's are dropped
            jitter = self._standard_normals(np.array([index]), 3)[0] * (
                c.start_jitter_m,
                c.start_jitter_m,
                c.start_jitter_rad,
            )
            self.state[index] = 0.0
            self.state[index, 0] = x + float(jitter[0])
            self.state[index, 1] = y + float(jitter[1])
            self.state[index, 2] = _wrap(np.array([theta + float(jitter[2])]))[0]
        self.t[list(indices)] = 0

    def place(self, indices: Sequence[int], states: Floats) -> None:
        """Put the listed cars (just reset) at `states` (one row of `STATE_FIELDS` each), as
        if their episodes had begun there; their generators go on as they were."""
        self.state[list(indices)] = states

    def signals(self) -> dict[str, Floats]:
        """The STL signals of every car (arrays of n; `CarEnv.signals` per car)."""
        x, y = self.state[:, 0], self.state[:, 1]
        return {
            "d_obs": obstacle_distances(self.layout, x, y),
            "d_goal": np.hypot(x - self.goal[0], y - self.goal[1]),
            "x": x.copy(),
            "y": y.copy(),
            "v": self.state[:, 3].copy(),
            "theta": self.state[:, 2].copy(),
            "t": self.t * self.step_seconds,
        }

    def observations(self) -> Floats:
        """Each car's `CarEnv` observation (float32 values, as float64), (n, 9)."""
        clipped = np.clip(self.state, self.observation_low, self.observation_high)
        return clipped.astype(np.float32).astype(np.float64)

    def step(self, actions: Floats) -> NDArray[np.int64]:
        """Advance every car by one env step under `actions` (n, 3); the cars' event codes."""
        actions = np.clip(np.asarray(actions, dtype=np.float32), -1.0, 1.0).astype(np.float64)
        longitudinal, steering = actions[:, 0], actions[:, 1]
        gear = np.where(actions[:, 2] >= 0, 1.0, -1.0)
        events = np.zeros(self.n, dtype=np.int64)
        moving = np.ones(self.n, dtype=bool)
        for _ in range(self.substeps):
            self._physics_step(moving, longitudinal, steering, gear)
            events[moving] = self._events(moving)
            moving &= events == 0
            if not moving.any():
                break
        self.t += 1
        return events

    def _physics_step(
        self, moving: NDArray[np.bool_], longitudinal: Floats, steering: Floats, gear: Floats
    ) -> None:
        c, dt = self.config, self.dt
        s = self.state[moving]
        lon, gear = longitudinal[moving], gear[moving]
        theta, v_old, psi_old = s[:, 2], s[:, 3], s[:, 8]
        rate = c.max_steer_rate_rad_s
        u3 = np.minimum(
            np.maximum((steering[moving] * c.max_steer_rad - psi_old) / dt, -rate), rate
        )
        psi = psi_old + u3 * dt
        v = np.where(lon > 0, v_old + lon * c.max_accel_m_s2 * gear * dt, v_old)
        slow = -lon * c.max_brake_m_s2 * dt
        v = np.where(lon < 0, np.copysign(np.maximum(np.abs(v) - slow, 0.0), v), v)
        v = np.copysign(np.maximum(np.abs(v) - c.rolling_resistance_m_s2 * dt, 0.0), v)
        v = np.minimum(np.maximum(v, -c.max_reverse_speed_m_s), c.max_speed_m_s)
        v_mean = 0.5 * (v_old + v)
        omega = -v_mean * np.tan(psi) / c.wheelbase_m
        turning = np.abs(omega * dt) > 1e-9
        radius = v_mean / np.where(turning, omega, 1.0)
        turned = theta + omega * dt
        forward_x = np.where(
            turning, radius * (np.sin(turned) - np.sin(theta)), v_mean * np.cos(theta) * dt
        )
        forward_y = np.where(
            turning, -radius * (np.cos(turned) - np.cos(theta)), v_mean * np.sin(theta) * dt
        )
        noise = np.zeros((len(s), 2))
        if c.noise_std_m_s > 0:
            noise = c.noise_std_m_s * self._standard_normals(np.flatnonzero(moving), 2)
        dx = forward_x / dt + noise[:, 0]
        dy = forward_y / dt + noise[:, 1]
        self.state[moving] = np.column_stack(
            [
                s[:, 0] + dx * dt,
                s[:, 1] + dy * dt,
                _wrap(turned),
                v,
                dx,
                dy,
                omega,
                (v - v_old) / dt,
                psi,
            ]
        )

    def _standard_normals(self, rows: NDArray[np.int64], count: int) -> Floats:
        """The next `count` standard normals of each listed car's generator, (len(rows),
        count): `normal(0, 1, count)` on each, from blocks drawn ahead (`NORMALS_BLOCK`)."""
        for index in rows[self._next_normal[rows] + count > NORMALS_BLOCK]:
            left = self._normals[index, self._next_normal[index] :]
            fresh = self._rngs[index].standard_normal(NORMALS_BLOCK - len(left))
            self._normals[index] = np.concatenate([left, fresh])
            self._next_normal[index] = 0
        taken = self._normals[rows[:, None], self._next_normal[rows, None] + np.arange(count)]
        self._next_normal[rows] += count
        return taken

    def _events(self, moving: NDArray[np.bool_]) -> NDArray[np.int64]:
        """`CarEnv._check_event` for the moving cars, as codes (0: none)."""
        x, y = self.state[moving, 0], self.state[moving, 1]
        outside = ~((x >= 0.0) & (x <= self.width) & (y >= 0.0) & (y <= self.height))
        collided = obstacle_distances(self.layout, x, y) < self.config.car_radius_m
        goal = np.hypot(x - self.goal[0], y - self.goal[1]) < self.config.goal_tolerance_m
        codes = np.zeros(len(x), dtype=np.int64)
        for event in reversed(EVENTS):  # the first that applies wins, as in CarEnv
            hit = {"left_workspace": outside, "collision": collided, "goal": goal}[event]
            codes[hit] = EVENTS.index(event) + 1
        return codes


def _wrap(angle: Floats) -> Floats:
    wrapped: Floats = np.mod(angle + math.pi, 2 * math.pi) - math.pi
    return wrapped
