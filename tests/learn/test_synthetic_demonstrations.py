"""Synthetic demonstrations recorded through the real recorder, for both worlds."""

import numpy as np

from peg_studio.experiments.demonstrations import record_synthetic
from peg_studio.tasks import load_task
from peg_studio.worlds import world_of
from peg_studio.worlds.car.env import CarControls


def test_grid_and_car_sessions_keep_each_intent_as_raw_device_values(tmp_path):
    for task_name in ("grid-5x5", "car-2d"):
        task = load_task(task_name)
        env = task.make_env()
        try:
            first, second = record_synthetic(
                task, env, ["good", "bad"], seed=3, out_dir=tmp_path / task_name
            )
        finally:
            env.close()
        assert first.operator == "synthetic:good" and second.operator == "synthetic:bad"
        assert first.input_device == "bot:good" and first.header["seed"] == 3
        assert second.header["seed"] == 4 and first.steps == len(first.raw) >= 1
        intent = world_of(task).make_demonstrator("good", env, 0).act(*env.reset(seed=0))
        keys = set(world_of(task).make_demonstrator("good", env, 0).raw(intent))
        assert keys in ({"clicked_cell"}, {"steering", "throttle", "brake", "gear"})
        assert all(set(raw) == keys for raw in first.raw)


def test_raw_device_values_are_json_ready():
    grid, car = load_task("grid-5x5"), load_task("car-2d")
    clicker = world_of(grid).make_demonstrator("good", grid.make_env(), 0)
    assert clicker.raw((np.int64(2), np.int64(3))) == {"clicked_cell": [2, 3]}
    driver = world_of(car).make_demonstrator("good", car.make_env(), 0)
    raw = driver.raw(CarControls(np.float32(-0.5), 0.25, 0.0, -1))
    assert raw == {"steering": -0.5, "throttle": 0.25, "brake": 0.0, "gear": -1}
    assert all(type(value) in (float, int) for value in raw.values())
