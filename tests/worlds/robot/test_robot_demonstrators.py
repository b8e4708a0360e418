"""The robot's synthetic demonstrators, recorded through the recorder: their verdicts
under the task's specs over seeds, and the planner's path."""

import itertools
import math

import numpy as np
import pytest

from peg_studio.experiments.demonstrations import record_synthetic
from peg_studio.stl.offline import robustness
from peg_studio.tasks import load_task
from peg_studio.worlds.car.layouts import BoxObstacle
from peg_studio.worlds.robot.demonstrators import PLANNED_CLEARANCE_M, plan_path, segment_is_clear
from peg_studio.worlds.robot.env import RobotEnv, RobotLayout

SEEDS = 12


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    task = load_task("mobile-robot")
    env = task.make_env()
    out = tmp_path_factory.mktemp("robot-demos")
    by_name = {
        name: record_synthetic(task, env, [name] * SEEDS, seed=40, out_dir=out / name)
        for name in ("good", "noisy", "bad", "bad-wander")
    }
    return task, by_name


def verdicts(task, sessions):
    """rho per spec name, one row per session."""
    return [
        {
            spec.name: float(robustness(spec.formula, s.signals, params=s.params)[0])
            for spec in task.specs
        }
        for s in sessions
    ]


def test_good_and_noisy_reach_the_goal_keeping_the_clearance(recorded):
    task, by_name = recorded
    for name in ("good", "noisy"):
        for rho in verdicts(task, by_name[name]):
            assert rho["avoid_obstacles"] >= 0 and rho["stay_in_area"] >= 0, name
            assert rho["reach_goal"] > 0, name
    good_power = [rho["low_power"] for rho in verdicts(task, by_name["good"])]
    noisy_power = [rho["low_power"] for rho in verdicts(task, by_name["noisy"])]
    assert min(good_power) >= 0 and min(noisy_power) < 0  # noisy drives faster


def test_bad_clips_an_obstacle_and_bad_wander_never_gets_there(recorded):
    task, by_name = recorded
    for rho in verdicts(task, by_name["bad"]):
        assert rho["avoid_obstacles"] < 0 and rho["reach_goal"] > 0
    for session in by_name["bad"]:
        assert np.min(session.signals["d_obs"]) > 0.4  # clipped, not crashed
    for rho in verdicts(task, by_name["bad-wander"]):
        assert rho["reach_goal"] < 0


def test_demonstrations_are_labelled_and_repeat_from_their_seed(recorded, tmp_path):
    task, by_name = recorded
    assert {s.operator for s in by_name["good"]} == {"synthetic:good"}
    again = record_synthetic(task, task.make_env(), ["good"], seed=40, out_dir=tmp_path)
    assert np.array_equal(again[0].signals["x"], by_name["good"][0].signals["x"])


def test_the_planned_path_goes_around_an_obstacle_in_the_way_with_the_clearance():
    env = RobotEnv()
    box = BoxObstacle(x=10.0, y=10.0, width=2.0, height=2.0)
    env.reset(options={"layout": RobotLayout((5.0, 10.0, 0.0), (15.0, 10.0), (box,))})
    path = plan_path(env, (5.0, 10.0), (15.0, 10.0), clearance_m=PLANNED_CLEARANCE_M)
    assert path[0] == (5.0, 10.0) and path[-1] == (15.0, 10.0) and len(path) == 4
    for a, b in itertools.pairwise(path):
        assert segment_is_clear(env, a, b, PLANNED_CLEARANCE_M)
    length = sum(math.dist(a, b) for a, b in itertools.pairwise(path))
    corner = 1.0 + 1.1 * PLANNED_CLEARANCE_M  # the grown corner's offset from the centre
    assert length == pytest.approx(2 * math.hypot(5.0 - corner, corner) + 2 * corner)
