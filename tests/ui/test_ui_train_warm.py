"""Train from the person's side: the training worker is up before S, and S trains in it."""

import importlib.util

import pytest

from peg_studio.ui.jobs import JobState
from peg_studio.ui.train import worker_imports
from peg_studio.worlds import all_worlds


def test_the_worker_is_warm_before_s_and_cancel_then_s_trains_in_a_fresh_one(studio, tmp_path):
    from peg_studio.experiments.demonstrations import record_synthetic
    from peg_studio.tasks import load_task

    task = load_task("car-2d")
    record_synthetic(
        task, task.make_env(), ["good", "bad"], seed=0, out_dir=tmp_path / "sessions" / "car-2d"
    )
    driver = studio("car-2d")
    driver.settle()
    jobs = driver.app.context.jobs
    assert jobs.spare is None  # nothing is started for a person who only records
    driver.play([{"key": "t"}, {"wait": "jobs"}])
    train = driver.scene
    first = jobs.spare
    assert first is not None and "stable_baselines3" in first.imports
    driver.wait_while(lambda: not first.warm, settle=False)  # torch and SB3 imported while choosing
    train.budgets, train.budget = {"tiny": 256}, "tiny"  # a test's budget, not a preset
    driver.play([{"key": "s"}, {"key": "escape"}], tail_frames=2)  # start, then cancel
    cancelled = train.train_job
    assert cancelled.worker is first
    driver.wait_while(lambda: cancelled.running, settle=False)
    assert cancelled.state is JobState.CANCELLED and train.status == "Training cancelled."
    driver.wait_while(lambda: first.alive, settle=False)  # Cancel ended that worker
    second = jobs.spare
    assert second is not None and second is not first
    driver.wait_while(lambda: not second.warm, settle=False)
    driver.play([{"key": "s"}], tail_frames=2)
    job = train.train_job
    assert job.worker is second
    driver.wait_while(lambda: train.result is None, timeout_s=300, settle=False)
    assert train.status.startswith("Done: success")
    driver.play([{"key": "escape"}], tail_frames=2)  # back to Home: the spare is ended
    assert driver.scene.name == "home" and jobs.spare is None


@pytest.mark.parametrize("world", all_worlds(), ids=lambda world: world.name)
def test_every_module_the_worker_imports_ahead_exists(world):
    """A misspelt name would only make the worker slower (it skips what fails): named here."""
    for module in worker_imports(world):
        assert importlib.util.find_spec(module) is not None, module
