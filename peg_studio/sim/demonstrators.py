"""Synthetic demonstrators: scripted "people" for experiments, examples and tests.

A demonstrator sees what a person sees (the observation and the step's info)
and answers with an *intent*, the same thing a person's input produces: the
neighbouring cell to click in the grid world, or `CarControls` for the car.
`intent_to_action` turns an intent into the env action. All randomness comes
from the seed given to `make_demonstrator`; same seed, same demonstration.

Names (`DEMONSTRATORS[kind]`):
- grid: `good` follows a shortest obstacle-free path from wherever it is
  (so it replans after a slip), preferring cells far from obstacles;
  `careful` keeps clear of obstacles the way a person who has seen a slip
  does: a step onto a cell costs it one extra step per obstacle beside that
  cell, so it walks around a gap between two obstacles when the way round is
  short; `noisy` is `good` clicking a random safe neighbour with probability
  0.25; `bad` walks to the nearest obstacle and steps on it.
- car: `good` follows a path planned with 4.5 m clearance from obstacles
  (waypoints jittered per episode where the clearance allows), at a cruise
  speed drawn per episode, with smooth steering noise; `noisy` likewise with
  more noise and a wider speed range; `bad` drives at the nearest obstacle
  and hits it; `bad-exit` drives out of the workspace across the nearest
  wall; `bad-close` takes a path with only 2 m clearance, reaching the goal
  but breaking the 3 m safety distance.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from peg_studio.errors import ConfigError
from peg_studio.sim.car import CarControls, CarEnv
from peg_studio.sim.car_driver import PurePursuit, plan_path, segment_is_clear
from peg_studio.sim.grid_maps import Cell, bfs_distances, hole_weighted_costs, neighbours
from peg_studio.sim.grid_world import GridWorldEnv

__all__ = [
    "DEMONSTRATORS",
    "CarDriver",
    "Demonstrator",
    "GridClicker",
    "Rollout",
    "intent_raw",
    "intent_to_action",
    "make_demonstrator",
    "run_demonstrator",
]

DEMONSTRATORS: Mapping[str, tuple[str, ...]] = {
    "grid": ("good", "careful", "noisy", "bad"),
    "car": ("good", "noisy", "bad", "bad-exit", "bad-close"),
}
NOISY_CLICK_PROB = 0.25
CAREFUL_HOLE_COST = 1.0
"""Extra steps the `careful` clicker pays per obstacle beside a cell it enters."""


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


CAR_STYLES: Mapping[str, DriverStyle] = {
    "good": DriverStyle(clearance_m=4.5),
    "noisy": DriverStyle(
        clearance_m=4.5, cruise_m_s=(3.0, 6.0), steering_noise=0.08, waypoint_jitter_m=0.6
    ),
    "bad": DriverStyle(clearance_m=None, target="obstacle", waypoint_jitter_m=0.0),
    "bad-exit": DriverStyle(clearance_m=None, target="outside", waypoint_jitter_m=0.0),
    "bad-close": DriverStyle(clearance_m=2.0, waypoint_jitter_m=0.0),
}
STEERING_NOISE_MEMORY = 0.8


class Demonstrator(Protocol):
    """What an input source needs from a scripted demonstrator."""

    label: str
    """Recorded as the session's operator, e.g. "synthetic:good"."""

    def reset(self, observation: Any, info: Mapping[str, Any]) -> None: ...

    def act(self, observation: Any, info: Mapping[str, Any]) -> Any: ...


def make_demonstrator(
    name: str, env: Any, seed: int, *, random_click_prob: float | None = None
) -> Demonstrator:
    """The demonstrator `name` for `env` (a gymnasium env, wrapped or not).

    `random_click_prob` overrides the grid clicker's probability of clicking a
    random safe neighbour instead of following its path.
    """
    base = env.unwrapped
    kind = _kind(base)
    if name not in DEMONSTRATORS[kind]:
        raise ConfigError(
            f"unknown {kind} demonstrator {name!r}; valid names: {', '.join(DEMONSTRATORS[kind])}"
        )
    rng = np.random.default_rng(seed)
    if kind == "grid":
        prob = NOISY_CLICK_PROB if name == "noisy" else 0.0
        if random_click_prob is not None:
            prob = random_click_prob
        if not 0.0 <= prob <= 1.0:
            raise ConfigError(f"random_click_prob must be in [0, 1], got {prob}")
        target = "obstacle" if name == "bad" else "goal"
        hole_cost = CAREFUL_HOLE_COST if name == "careful" else 0.0
        return GridClicker(
            base, rng, target=target, random_click_prob=prob, label=name, hole_cost=hole_cost
        )
    return CarDriver(base, rng, CAR_STYLES[name], label=name)


def _kind(base: Any) -> str:
    if isinstance(base, GridWorldEnv):
        return "grid"
    if isinstance(base, CarEnv):
        return "car"
    raise ConfigError(
        f"no synthetic demonstrators for {type(base).__name__}; "
        "they drive the grid world and the car"
    )


class GridClicker:
    """Clicks, from its current cell, the neighbour one step closer to its target.

    The target is the goal (`good`, `careful`, `noisy`) or the nearest
    obstacle (`bad`). Distances are path costs through obstacle-free cells
    (`hole_weighted_costs`; with `hole_cost=0` the step counts of breadth-first
    search), so the path is a cheapest safe one from wherever a slip left the
    agent; among equally cheap moves it prefers the cell farthest from
    obstacles, then a random one. With probability `random_click_prob` it
    clicks a uniformly random non-obstacle neighbour instead.
    """

    def __init__(
        self,
        env: GridWorldEnv,
        rng: np.random.Generator,
        *,
        target: str,
        random_click_prob: float,
        label: str,
        hole_cost: float = 0.0,
    ) -> None:
        self.env = env
        self.rng = rng
        self.random_click_prob = random_click_prob
        self.label = f"synthetic:{label}"
        if target == "goal":
            goal = env.state_to_cell(env.goal_state)
            self._distance = hole_weighted_costs(env.desc, goal, hole_cost)
            return
        cells = [env.state_to_cell(s) for s in sorted(env.obstacle_states)]
        if not cells:
            raise ConfigError("the bad grid demonstrator needs a map with at least one obstacle")
        self._distance = bfs_distances(env.desc, cells)

    def reset(self, observation: Any, info: Mapping[str, Any]) -> None:
        """Nothing to forget: the clicker plans from the current cell at every step."""

    def act(self, observation: Any, info: Mapping[str, Any]) -> Cell:
        env = self.env
        cell = env.state_to_cell(int(observation))
        around = neighbours(cell, env.nrow, env.ncol)
        safe = [c for c in around if env.desc[c[0]][c[1]] != "H"]
        if self.random_click_prob > 0 and self.rng.random() < self.random_click_prob and safe:
            return safe[int(self.rng.integers(len(safe)))]
        reachable = [c for c in around if self._distance[c] >= 0]
        if not reachable:
            raise ConfigError(f"the grid demonstrator is stuck at {cell}: no neighbour leads on")
        nearest = min(self._distance[c] for c in reachable)
        closer = [c for c in reachable if self._distance[c] == nearest]
        clearance = [env.signals_at(env.cell_to_state(*c))["d_obs"] for c in closer]
        best = [c for c, d in zip(closer, clearance, strict=True) if d == max(clearance)]
        return best[int(self.rng.integers(len(best)))]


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


def intent_to_action(env: Any, intent: Any) -> Any:
    """The env action for a demonstrator's intent (a clicked cell, or car controls).

    Raises ConfigError for a clicked cell that is not a neighbour of the agent.
    """
    base = env.unwrapped
    if isinstance(base, GridWorldEnv):
        action = base.action_towards(intent)
        if action is None:
            cell = base.state_to_cell(base.state)
            raise ConfigError(f"clicked cell {tuple(intent)} is not a neighbour of {cell}")
        return action
    return base.action_from_controls(*intent)


def intent_raw(intent: Any) -> dict[str, Any]:
    """The raw device values a session records for an intent, as a person's device gives them."""
    if isinstance(intent, CarControls):
        steering, throttle, brake, gear = intent
        return {
            "steering": float(steering),
            "throttle": float(throttle),
            "brake": float(brake),
            "gear": int(gear),
        }
    return {"clicked_cell": [int(intent[0]), int(intent[1])]}


@dataclass(frozen=True)
class Rollout:
    """One synthetic demonstration: signals with one sample per state (reset included).

    `signals[name]` has `steps + 1` float64 samples; `actions` has `steps`;
    `observations` `steps + 1`; `outcome` is "terminated", "truncated" or "stopped"
    (the step cap of `run_demonstrator` was reached first).
    """

    label: str
    signals: Mapping[str, np.ndarray]
    params: Mapping[str, float]
    observations: tuple[Any, ...]
    actions: tuple[Any, ...]
    intents: tuple[Any, ...]
    rewards: np.ndarray
    final_info: Mapping[str, Any]
    outcome: str

    @property
    def steps(self) -> int:
        return len(self.actions)


def run_demonstrator(
    env: Any, demonstrator: Demonstrator, *, seed: int, max_steps: int | None = None
) -> Rollout:
    """Play one episode of `env` from `reset(seed=seed)` with `demonstrator`."""
    observation, info = env.reset(seed=seed)
    demonstrator.reset(observation, info)
    params = dict(info.get("params", {}))
    samples = [info["signals"]]
    observations, actions, intents, rewards = [observation], [], [], []
    outcome = "stopped"
    while max_steps is None or len(actions) < max_steps:
        intent = demonstrator.act(observation, info)
        action = intent_to_action(env, intent)
        observation, reward, terminated, truncated, info = env.step(action)
        intents.append(intent)
        actions.append(action)
        observations.append(observation)
        rewards.append(float(reward))
        samples.append(info["signals"])
        if terminated or truncated:
            outcome = "terminated" if terminated else "truncated"
            break
    signals = {name: np.array([s[name] for s in samples], dtype=np.float64) for name in samples[0]}
    return Rollout(
        label=demonstrator.label,
        signals=signals,
        params=params,
        observations=tuple(observations),
        actions=tuple(actions),
        intents=tuple(intents),
        rewards=np.array(rewards, dtype=np.float64),
        final_info=info,
        outcome=outcome,
    )
