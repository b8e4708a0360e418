"""Each synthetic highway driver breaks what its name says and keeps every other spec."""

import pytest

from peg_studio.task_monitor import TaskMonitor
from peg_studio.tasks import load_task
from peg_studio.worlds import world_of

SEEDS = range(200, 208)
BREAKS = {
    "good": set(),
    "noisy": set(),
    "tailgater": {"safe_distance"},
    "weaver": {"lane_centre"},
    "speeder": {"speed_limit"},
}


def verdicts(task, name, seed):
    env = task.make_env()
    driver = world_of(task).make_demonstrator(name, env, seed)
    monitor = TaskMonitor(task)
    observation, info = env.reset(seed=seed)
    monitor.reset(info["params"])
    monitor.update(info["signals"])
    driver.reset(observation, info)
    while True:
        action = driver.to_action(driver.act(observation, info))
        observation, _, terminated, truncated, info = env.step(action)
        monitor.update(info["signals"])
        if terminated or truncated:
            break
    broken = {
        spec.name for spec, value in zip(task.specs, monitor.values, strict=True) if value < 0
    }
    return broken, info["event"]


@pytest.mark.parametrize("name", sorted(BREAKS))
def test_each_driver_breaks_only_what_its_name_says(name):
    task = load_task("highway")
    for seed in SEEDS:
        broken, event = verdicts(task, name, seed)
        assert broken == BREAKS[name], f"{name} seed {seed}: broke {broken}"
        assert event is None, f"{name} seed {seed}: {event}"  # drove the whole episode


def test_the_noisy_driver_wanders_more_than_the_good_one():
    task = load_task("highway")

    def wander(name):
        env = task.make_env()
        driver = world_of(task).make_demonstrator(name, env, 5)
        observation, info = env.reset(seed=5)
        driver.reset(observation, info)
        offsets = []
        for _ in range(150):
            observation, _, _, _, info = env.step(driver.to_action(driver.act(observation, info)))
            offsets.append(info["signals"]["d_lane"])
        return sum(offsets) / len(offsets)

    assert wander("noisy") > 1.3 * wander("good")
