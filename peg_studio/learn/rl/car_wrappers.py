"""The car's observation and action as a policy network sees them: gym wrappers that
scale the observation to about [-1, 1] and keep the gear forward.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from numpy.typing import NDArray

__all__ = ["CarObservation", "CarObservationScale", "ForwardGear"]


class CarObservationScale:
    """The car's observation scaled for a policy network: x and y to [-1, 1] over the
    workspace, the heading as (cos, sin), speed and steering angle as fractions of
    their limits, range readings as fractions of the sensor range (ours). Called with
    rows of observations (n, 9 [+ rays]), as many envs stepped together give them."""

    def __init__(self, config: Any, width: float, height: float) -> None:
        self.size = 6 + (config.n_rays if config.sensors else 0)
        self._width, self._height = float(width), float(height)
        self._speed = max(config.max_speed_m_s, config.max_reverse_speed_m_s)
        self._steer = config.max_steer_rad
        self._range = config.sensor_range_m

    def space(self) -> gymnasium.spaces.Box:
        return gymnasium.spaces.Box(-1.5, 1.5, shape=(self.size,), dtype=np.float32)

    def __call__(self, observations: NDArray[Any]) -> NDArray[np.float32]:
        observations = np.asarray(observations, dtype=np.float32)
        x, y, theta, v = (observations[:, i] for i in range(4))
        values = np.column_stack(
            [
                2.0 * x / self._width - 1.0,
                2.0 * y / self._height - 1.0,
                np.cos(theta),
                np.sin(theta),
                v / self._speed,
                observations[:, 8] / self._steer,
                observations[:, 9:] / self._range,
            ]
        )
        clipped: NDArray[np.float32] = np.clip(values, -1.5, 1.5).astype(np.float32)
        return clipped


class CarObservation(gymnasium.ObservationWrapper):
    """The car env with its observation scaled by `CarObservationScale`."""

    def __init__(self, env: Any) -> None:
        super().__init__(env)
        base = env.unwrapped
        self.scale = CarObservationScale(base.config, base.width, base.height)
        self.observation_space = self.scale.space()

    def observation(self, observation: NDArray[np.float32]) -> NDArray[np.float32]:
        scaled: NDArray[np.float32] = self.scale(np.asarray(observation)[None, :])[0]
        return scaled


class ForwardGear(gymnasium.ActionWrapper):
    """The policy controls [longitudinal, steering] and the gear stays forward: a
    random gear axis would reverse the car on half of PPO's exploratory steps, and
    no demonstration of the car task reverses (ours)."""

    def __init__(self, env: Any) -> None:
        super().__init__(env)
        self.action_space = gymnasium.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)

    def action(self, action: NDArray[np.float32]) -> NDArray[np.float32]:
        longitudinal, steering = np.clip(action, -1.0, 1.0)
        return np.array([longitudinal, steering, 1.0], dtype=np.float32)
