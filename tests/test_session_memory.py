"""A take's memory: the recorder keeps a few hundred bytes per step, not a Python object tree.

bench/bench_record_memory.py measures it in full (library and studio, car and
grid, up to 20k steps); this is its cheap guard.
"""

import gc
import tracemalloc

from peg_studio.session import SessionRecorder
from peg_studio.tasks import load_task
from peg_studio.worlds import world_of
from peg_studio.worlds.car.env import CarControls

WARM_UP = 200
STEPS = 2000
CAR_BYTES_PER_STEP = 600
"""Measured about 350 (of which the env's own trail, a list of (x, y) tuples, is about 110);
about 1200 when every step kept its observation, action, raw values and signals as
Python lists, dicts and floats."""


def test_a_car_take_keeps_a_few_hundred_bytes_per_step(tmp_path):
    task = load_task("car-2d")
    env = task.make_env(max_steps=WARM_UP + STEPS + 10)
    circle = CarControls(-1.0, 0.6, 0.0, 1)  # circles in the open for as long as it is asked
    driver = world_of(task).make_demonstrator("good", env, 0)
    action, raw = driver.to_action(circle), driver.raw(circle)
    tracing = tracemalloc.is_tracing()
    if not tracing:
        tracemalloc.start()
    try:
        recorder = SessionRecorder.create(
            tmp_path, task=task, env=env, seed=0, operator="test", input_device="bot:circle"
        )
        for _ in range(WARM_UP):
            recorder.step(action, raw=raw)
        gc.collect()
        before = tracemalloc.get_traced_memory()[0]
        for _ in range(STEPS):
            recorder.step(action, raw=raw)
        gc.collect()
        per_step = (tracemalloc.get_traced_memory()[0] - before) / STEPS
    finally:
        if not tracing:
            tracemalloc.stop()
    assert not recorder.episode_over
    session = recorder.close("stopped")
    env.close()
    assert session.steps == WARM_UP + STEPS and len(session.raw) == session.steps
    assert session.raw[-1] == raw and session.observations.shape[0] == session.steps + 1
    assert per_step < CAR_BYTES_PER_STEP, f"{per_step:.0f} bytes kept per recorded step"
