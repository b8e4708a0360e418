"""The Train screen for the highway, driven by its buttons: the reward source, budget and seed
chosen from the widgets, a run started and cancelled, one trained and kept, then replayed."""

import json
from pathlib import Path

from peg_studio.ui.jobs import JobState

TEST_BUDGETS = {"test (512 steps)": 512, "test (256 steps)": 256}
"""A test's budgets, not presets: one PPO rollout either way, then the ten test episodes."""


def test_the_train_screens_buttons_train_cancel_and_replay_a_highway_policy(studio):
    driver = studio("highway")
    driver.settle()
    driver.play([{"key": "t"}, {"wait": "jobs"}])
    train = driver.scene
    assert train.name == "train" and train.learner == "PPO"
    assert train.sources == ["learned", "manual", "expert"]
    assert len(train.session_paths) >= 3  # the bundled highway examples
    assert not train.world.previews_rewards and train.heatmap is None

    driver.play(
        [
            {"click": "train.source"},
            {"click": "train.source.option.Expert reward (hand-written)", "after": 3},
            {"wait": "jobs"},
        ]
    )
    assert train.source == "expert"
    assert not train.named["train.aggregate"].is_enabled  # graph settings: learned only
    train.budgets, train.budget = TEST_BUDGETS, next(iter(TEST_BUDGETS))
    train.resize(driver.app.context.window_size)  # the budget drop-down lists it
    driver.play(
        [
            {"click": "train.budget"},
            {"click": "train.budget.option.test (256 steps)", "after": 3},
            {"click": "train.seed_up", "after": 3},
        ]
    )
    assert train.request.budget == 256 and train.request.seed == train.context.seed + 1

    driver.play([{"click": "train.start", "after": 2}], tail_frames=2)
    job = train.train_job
    assert job is not None and job.running
    assert not train.named["train.start"].is_enabled and train.named["train.cancel"].is_enabled
    cancelled_run = train.last_run
    driver.play([{"click": "train.cancel", "after": 2}])
    driver.settle()
    assert job.state is JobState.CANCELLED and train.status == "Training cancelled."
    assert train.named["train.start"].is_enabled

    driver.play([{"click": "train.start", "after": 2}], tail_frames=2)
    job = train.train_job
    driver.wait_while(lambda: job.running)
    assert job.state is JobState.DONE, job.failure
    assert train.last_run != cancelled_run and train.status.startswith("Done: success")
    record = json.loads((train.last_run / "run.json").read_text())
    configuration = record["configuration"]
    assert configuration["source"] == "expert" and configuration["budget"] == 256
    assert configuration["seed"] == train.seed
    assert Path(record["result"]["policy"]).name == "ppo_expert.pt"
    assert record["result"]["evaluation"]["episodes"] == 10

    driver.play([{"click": "train.replay"}], tail_frames=5)
    replay = driver.scene
    assert replay.name == "replay" and replay.current_run.folder == train.last_run
    driver.wait_while(lambda: not replay.episodes, settle=False)
    assert replay.episodes[0]["frames"]
