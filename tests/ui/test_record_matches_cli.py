"""Keys pressed in the studio's Record scene and `peg-studio record` with the same script
write the same session: F5 records, P pauses, Enter stops and saves, Backspace discards."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from peg_studio.cli import main
from peg_studio.session import read_session
from peg_studio.session.take import TakeState

# (studio key, script entry) pairs; a move while paused is read and not stepped in both
SAVED_TAKE = [
    ("right", {"move": "right"}),
    ("p", {"buttons": ["pause"]}),
    ("left", {"move": "left"}),
    ("p", {"buttons": ["pause"]}),
    ("down", {"move": "down"}),
    ("down", {"move": "down"}),
    ("return", {"buttons": ["confirm"]}),
]
DISCARDED_TAKE = [("right", {"move": "right"}), ("backspace", {"buttons": ["discard"]})]


def _recorded_by_cli(tmp_path: Path, name: str, entries: list[dict], seed: int, capsys):
    script = tmp_path / f"{name}.json"
    script.write_text(json.dumps(entries))
    args = ["--task", "grid-5x5", "--input", f"script:{script}", "--seed", str(seed)]
    assert main(["record", *args, "--out", str(tmp_path / name)]) == 0
    return read_session(capsys.readouterr().out.strip())


def _recorded_in_studio(driver, keys: list[str]):
    recording = driver.scene.recording
    driver.play([{"key": "f5"}])
    driver.settle()  # the take's file is opened in a job
    assert recording.status is TakeState.RECORDING
    driver.play([{"key": key} for key in keys])
    driver.settle()  # and closed in one
    return read_session(recording.take.path)


def _assert_same_recording(studio, cli) -> None:
    """Everything but who recorded it, with what device, and when."""
    for name in ("task_name", "seed", "steps", "outcome", "params"):
        assert getattr(studio, name) == getattr(cli, name), name
    for name in ("task", "env", "map", "dt", "signal_names"):
        assert studio.header[name] == cli.header[name], name
    for name in ("observations", "actions", "rewards", "sim_time"):
        assert np.array_equal(getattr(studio, name), getattr(cli, name)), name
    assert studio.signals.keys() == cli.signals.keys()
    for name in studio.signals:
        assert np.array_equal(studio.signals[name], cli.signals[name]), name
    assert [p.step for p in studio.pauses] == [p.step for p in cli.pauses]
    assert [p.resumed_at is None for p in studio.pauses] == [
        p.resumed_at is None for p in cli.pauses
    ]


def test_keys_in_the_studio_record_what_the_cli_records_from_the_same_script(
    studio, tmp_path, capsys
):
    driver = studio("grid-5x5")
    driver.play([{"key": "r", "after": 2}])
    assert driver.scene.name == "record" and driver.scene.recording.seed == 0
    saved = _recorded_in_studio(driver, [key for key, _ in SAVED_TAKE])
    discarded = _recorded_in_studio(driver, [key for key, _ in DISCARDED_TAKE])

    assert saved.steps == 3 and saved.outcome == "stopped" and len(saved.pauses) == 1
    assert (discarded.seed, discarded.steps, discarded.outcome) == (1, 1, "discarded")
    cli_saved = _recorded_by_cli(tmp_path, "saved", [e for _, e in SAVED_TAKE], 0, capsys)
    cli_discarded = _recorded_by_cli(
        tmp_path, "discarded", [e for _, e in DISCARDED_TAKE], 1, capsys
    )
    _assert_same_recording(saved, cli_saved)
    _assert_same_recording(discarded, cli_discarded)
    assert (saved.input_device, cli_saved.input_device) == ("keyboard", "script:saved.json")
