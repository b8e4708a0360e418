"""Car demonstrators, judged by the task's own STL specs: good ones satisfy every hard spec."""

import numpy as np
import pytest

from peg_studio.errors import ConfigError
from peg_studio.sim.demonstrators import run_demonstrator
from peg_studio.stl import robustness
from peg_studio.tasks import list_tasks, load_task
from peg_studio.worlds import world_of
from peg_studio.worlds.car import WORLD
from peg_studio.worlds.car.demonstrators import CAR_STYLES
from peg_studio.worlds.car.env import CarControls

CAR_TASKS = [task for task in list_tasks() if world_of(task) is WORLD]
make_demonstrator = WORLD.make_demonstrator
SEEDS = range(6)


def spec_verdicts(task, rollout):
    return {
        spec.name: float(robustness(spec.formula, rollout.signals, params=rollout.params)[0])
        for spec in task.specs
    }


def drive(task, name, seed, **overrides):
    env = task.make_env(**overrides)
    rollout = run_demonstrator(env, make_demonstrator(name, env, seed), seed=seed)
    return rollout, spec_verdicts(task, rollout)


@pytest.mark.parametrize("task", CAR_TASKS, ids=lambda t: t.name)
@pytest.mark.parametrize("name", ["good", "noisy"])
def test_good_drivers_satisfy_every_spec_quickly(task, name):
    for seed in SEEDS:
        rollout, rho = drive(task, name, seed)
        assert rollout.final_info["event"] == "goal", (seed, rollout.final_info)
        assert all(value >= 0 for value in rho.values()), (seed, rho)
        assert rollout.steps < 200  # about 8-12 s of driving at 10 decisions per second


@pytest.mark.parametrize("layout", ["two-blocks", "roundabout", "open"])
def test_good_driver_works_on_the_other_layouts(layout):
    task = load_task("car-2d")
    for seed in range(3):
        rollout, rho = drive(task, "good", seed, layout=layout)
        assert rollout.final_info["event"] == "goal" and min(rho.values()) >= 0, (seed, rho)


@pytest.mark.parametrize(
    "name,event,broken",
    [
        ("bad", "collision", "avoid_obstacles"),
        ("bad-exit", "left_workspace", "stay_in_workspace"),
        ("bad-close", "goal", "avoid_obstacles"),
    ],
)
def test_bad_drivers_violate_a_hard_spec(name, event, broken):
    task = load_task("car-2d")
    for seed in SEEDS:
        rollout, rho = drive(task, name, seed)
        assert rollout.final_info["event"] == event
        assert rho[broken] < 0 and task.spec(broken).hard
    assert rho["reach_goal"] >= 0 if name == "bad-close" else rho["reach_goal"] < 0


@pytest.mark.parametrize("name", ["good", "noisy"])
def test_a_drivers_steering_has_the_sign_of_its_turns(name):
    """Positive steering is the driver's right: the heading falls (clockwise) while it is held."""
    rollout, _ = drive(load_task("car-2d"), name, 1)
    theta = np.unwrap(rollout.signals["theta"])
    steering = np.array([intent.steering for intent in rollout.intents])
    turns = np.diff(theta)[: len(steering)]
    assert np.sum(steering[: len(turns)] * turns) < 0
    assert steering.max() > 0.2 and steering.min() < -0.2  # it turns both ways round the box


def test_same_seed_same_drive():
    task = load_task("car-2d")
    first, _ = drive(task, "noisy", 4)
    second, _ = drive(task, "noisy", 4)
    third, _ = drive(task, "noisy", 5)
    assert first.intents == second.intents and first.intents != third.intents
    assert all(isinstance(intent, CarControls) for intent in first.intents)
    assert all(-1 <= i.steering <= 1 and 0 <= i.throttle <= 1 for i in first.intents)


def test_names_labels_and_errors():
    env = load_task("car-2d").make_env()
    assert set(WORLD.demonstrators) >= {"good", "bad", "noisy"}
    assert set(WORLD.demonstrators) == set(CAR_STYLES), "a style per name, a name per style"
    assert make_demonstrator("bad-exit", env, 0).label == "synthetic:bad-exit"
    with pytest.raises(ConfigError, match="unknown car demonstrator 'fast'; valid names: good"):
        make_demonstrator("fast", env, 0)
    open_env = load_task("car-2d").make_env(layout="open")
    with pytest.raises(ConfigError, match=r"needs an obstacle.*try bad-exit"):
        make_demonstrator("bad", open_env, 0)
