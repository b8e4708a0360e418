"""Train from the person's side: what to train on and how, each run kept, Replay picks one."""

import json
from pathlib import Path

from session_helpers import record_grid_session


def test_the_choices_made_on_train_are_the_run_kept_and_replay_picks_the_newest(studio, tmp_path):
    own = tmp_path / "sessions" / "grid-5x5"
    for seed in (0, 1):
        record_grid_session(own, seed=seed, outcome=None)
    parked = record_grid_session(own, seed=2, outcome=None, stop_after=1)
    driver = studio("grid-5x5")
    driver.settle()
    driver.play([{"key": "t"}, {"wait": "jobs"}])
    train = driver.scene
    everything = len(train.session_paths)
    assert everything > 2  # the bundled examples are there by default
    driver.play(
        [
            {"click": "train.sessions"},
            {"click": "train.sessions.option.Own sessions only", "after": 3},
            {"wait": "jobs"},
        ]
    )
    assert train.which == "own" and len(train.session_paths) == 2  # the incomplete take is out
    driver.play(
        [
            {"click": "train.complete"},
            {"click": "train.seed_up", "after": 3},
            {"key": "]", "after": 3},
            {"click": "train.aggregate", "after": 3},
            {"click": "train.hard_above_soft", "after": 3},
            {"wait": "jobs"},
        ]
    )
    assert str(parked.path) in train.session_paths and len(train.session_paths) == 3
    assert train.named["train.complete"].text == "Incomplete takes included"
    assert train.named["train.aggregate"].text == "Aggregate: votes"
    assert train.named["train.hard_above_soft"].text == "Hard > soft: on"
    driver.play([{"key": "s"}, {"wait": "jobs"}])
    first = train.last_run
    record = json.loads((first / "run.json").read_text())
    configuration = record["configuration"]
    assert configuration["seed"] == 2 and configuration["source"] == "learned"
    assert configuration["graph_aggregate"] == "votes" and configuration["hard_above_soft"]
    assert sorted(configuration["sessions"]) == sorted(
        str(Path(path).resolve()) for path in train.session_paths
    )
    assert record["result"]["evaluation"]["trials"] == 100

    driver.play([{"key": "["}, {"key": "s"}, {"wait": "jobs"}])  # a second run, seed 1
    second = train.last_run
    assert second != first and (first / "run.json").is_file()  # the first run is kept
    driver.play([{"key": "p"}, {"wait": "jobs"}], tail_frames=5)
    replay = driver.scene
    assert [run.folder for run in replay.runs] == [second, first]  # newest first
    assert replay.current_run.folder == second
    assert replay.current_run.record["configuration"]["seed"] == 1
    driver.play(
        [
            {"click": "replay.runs"},
            {"click": f"replay.runs.option.{replay.runs[1].label}", "after": 3},
            {"wait": "jobs", "after": 5},
        ],
        tail_frames=5,
    )
    assert replay.current_run.folder == first and len(replay.episodes) == 10
