"""The expert reward's distance to the goal goes round the obstacle, not through it."""

import math

import numpy as np
import pytest

from peg_studio.worlds.car.env import CarEnv


def test_path_distance_is_straight_in_the_open_and_longer_behind_the_obstacle():
    env = CarEnv(layout="paper")
    distance = env.goal_path_distance(4.0)
    gx, gy = env.goal
    assert distance(np.array([gx]), np.array([gy]))[0] == pytest.approx(0.0, abs=0.3)
    open_point = (gx - 5.0, gy)  # nothing between it and the goal
    assert distance(np.array([open_point[0]]), np.array([open_point[1]]))[0] == pytest.approx(
        5.0, abs=0.3
    )
    start = env.layout.start
    straight = math.hypot(gx - start[0], gy - start[1])
    assert distance(np.array([start[0]]), np.array([start[1]]))[0] > straight + 2.0
    # along the diagonal through the box the distance stops falling before the box
    t = np.linspace(0.0, 0.4, 20)
    xs, ys = start[0] + t * (gx - start[0]), start[1] + t * (gy - start[1])
    assert np.all(np.isfinite(distance(xs, ys)))
    assert distance(xs[-1:], ys[-1:])[0] > straight * (1 - 0.4)
