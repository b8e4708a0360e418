"""The batched car dynamics drive exactly the episodes of the pymunk env, car by car."""

import numpy as np
import pytest

from peg_studio.errors import ConfigError
from peg_studio.worlds.car.batch import EVENTS, obstacle_distances
from peg_studio.worlds.car.env import CarEnv
from peg_studio.worlds.car.layouts import LAYOUTS


@pytest.mark.parametrize("layout", sorted(LAYOUTS))
def test_analytic_obstacle_distance_is_pymunks(layout):
    env = CarEnv(layout=layout)
    rng = np.random.default_rng(0)
    x = rng.uniform(-5, env.width + 5, 500)
    y = rng.uniform(-5, env.height + 5, 500)
    expected = [env.obstacle_distance(a, b) for a, b in zip(x, y, strict=True)]
    assert obstacle_distances(env.layout, x, y) == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize(
    "config",
    [{}, {"layout": "roundabout", "rolling_resistance_m_s2": 0.5, "noise_std_m_s": 0.2}],
)
def test_each_car_drives_the_episode_the_env_drives_with_its_seed(config):
    n = 5
    envs = [CarEnv(max_steps=200, **config) for _ in range(n)]
    cars = envs[0].batch(n)
    seeds = list(range(40, 40 + n))
    for env, seed in zip(envs, seeds, strict=True):
        env.reset(seed=seed)
    cars.reset(range(n), seeds)
    rng = np.random.default_rng(1)
    events_seen = set()
    for _ in range(300):
        actions = rng.uniform(-1, 1, (n, 3)).astype(np.float32)
        actions[:, 0] = 0.4 + 0.6 * actions[:, 0]  # mostly throttle, mostly forward gear:
        actions[:, 2] = 0.4 + 0.6 * actions[:, 2]  # the cars get somewhere
        codes = cars.step(actions)
        signals = cars.signals()
        observations = cars.observations()
        for i, env in enumerate(envs):
            observation, _, terminated, truncated, info = env.step(actions[i])
            assert codes[i] == (0 if env.event is None else EVENTS.index(env.event) + 1)
            np.testing.assert_allclose(cars.state[i], env.state.as_array(), rtol=0, atol=1e-9)
            np.testing.assert_allclose(observations[i], observation, rtol=0, atol=1e-5)
            for name, value in info["signals"].items():
                assert signals[name][i] == pytest.approx(value, abs=1e-9), name
            events_seen.add(env.event)
            if terminated or truncated:
                env.reset()
                cars.reset([i], [None])
    assert len(events_seen) > 1, "random driving ends some episodes on an event"


def test_cars_without_sensors_only():
    with pytest.raises(ConfigError, match="sensors"):
        CarEnv(sensors=True).batch(2)
