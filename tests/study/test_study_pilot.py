"""Headless pilots of every bundled study; a participant id used twice; resuming after SIGKILL."""

from __future__ import annotations

import getpass
import os
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from peg_studio.cli import main
from peg_studio.errors import ConfigError
from peg_studio.session import read_session
from peg_studio.study.log import read_log
from peg_studio.study.participant import ParticipantRun, file_sha256, plan
from peg_studio.study.protocol import load_study

ROOT = Path(__file__).resolve().parents[2]


def _log(data: Path, participant: str = "P01") -> list[dict]:
    return read_log(data / "participants" / participant / "session-1" / "study-log.jsonl")


def _check_complete(study, data: Path, participant: str = "P01") -> list[dict]:
    """Every step of the plan done exactly once; every session file in the folder logged."""
    records = _log(data, participant)
    header = records[0]
    steps = plan(study, [study.block(name) for name in header["order"]])
    done = Counter(r["step"] for r in records if r.get("done"))
    assert done == Counter(step.key for step in steps)
    assert records[-1]["type"] == "finished"
    folder = data / "participants" / participant / "session-1"
    ended = [r for r in records if r["type"] == "trial_ended"]
    for record in ended:
        assert file_sha256(folder / record["file"]) == record["sha256"]
        assert not read_session(folder / record["file"]).truncated
    logged = {r["file"] for r in records if r["type"] in ("trial_ended", "trial_interrupted")}
    on_disk = {p.relative_to(folder).as_posix() for p in (folder / "sessions").glob("*.pegs")}
    assert on_disk == logged
    return records


@pytest.mark.parametrize("name", ["grid", "car", "survey"])
def test_a_headless_pilot_runs_every_bundled_study_to_the_end(name, tmp_path, capsys):
    study = load_study(name)
    argv = ["study", "run", name, "--participant", "P01", "--input", "bot:good", "--headless"]
    assert main([*argv, "--data", str(tmp_path)]) == 0
    records = _check_complete(study, tmp_path)
    trials = [r for r in records if r["type"] == "trial_ended"]
    assert len(trials) == sum(b.practice + b.trials for b in study.blocks)
    assert [r["practice"] for r in trials].count(True) == sum(b.practice for b in study.blocks)
    assert all(r["outcome"] == "goal_reached" for r in trials if name == "car")
    if name == "survey":
        (batch,) = [r for r in records if r["type"] == "batch_rated"]
        assert len(batch["demos"]) == len(study.blocks[0].demonstrations)
        assert sorted(batch["priority"]) == sorted(study.blocks[0].task.spec_names)
        assert batch["attention"]["expected"] == 2
    assert "done; log" in capsys.readouterr().out


def test_an_id_already_in_the_study_is_refused_unless_resumed(tmp_path, capsys):
    argv = ["study", "run", "grid", "--participant", "P01", "--input", "bot:good", "--headless"]
    assert main([*argv, "--data", str(tmp_path)]) == 0
    assert main([*argv, "--data", str(tmp_path)]) == 1
    assert "participant P01 (session 1) is already in study 'grid-paper'" in capsys.readouterr().err
    assert main([*argv, "--data", str(tmp_path), "--session", "2"]) == 0
    assert _log(tmp_path)[0]["participant_number"] == 1
    with pytest.raises(ConfigError, match="has not started study"):
        ParticipantRun.begin(load_study("grid"), tmp_path, "P02", resume=True)
    for bad in ("", "P 01", "../x", getpass.getuser()):
        with pytest.raises(ConfigError, match=r"participant id|login name"):
            ParticipantRun.begin(load_study("grid"), tmp_path, bad)


def _pilot(data: Path, *extra: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "SDL_VIDEODRIVER": "dummy"}
    argv = ["study", "run", "grid", "--participant", "P01", "--input", "bot:noisy", "--headless"]
    return subprocess.Popen(
        [sys.executable, "-m", "peg_studio", *argv, "--data", str(data), *extra],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.mark.parametrize("seed", range(3))
def test_resume_after_sigkill_at_a_random_moment_loses_and_repeats_no_trial(tmp_path, seed):
    """Killed once the log exists, after a random delay; the resumed run finishes the plan."""
    rng = np.random.default_rng(seed)
    child = _pilot(tmp_path)
    log = tmp_path / "participants" / "P01" / "session-1" / "study-log.jsonl"
    deadline = time.monotonic() + 60
    while not log.exists() and time.monotonic() < deadline and child.poll() is None:
        time.sleep(0.005)
    time.sleep(float(rng.uniform(0.0, 1.5)))
    child.send_signal(signal.SIGKILL)
    child.communicate()
    before = {r["seq"]: r for r in _log(tmp_path)}
    resumed = _pilot(tmp_path, "--resume")
    _out, err = resumed.communicate(timeout=120)
    assert resumed.returncode == 0, err
    records = _check_complete(load_study("grid"), tmp_path)
    assert all(records[seq] == record for seq, record in before.items())  # appended only
    assert [r["seq"] for r in records] == list(range(len(records)))
    for record in records:
        if record["type"] == "trial_interrupted":
            assert "run again" in record["reason"]


MID_TAKE = r"""
import os, signal, sys
from peg_studio.study.participant import ParticipantRun
from peg_studio.study.pilot import open_trial
from peg_studio.study.protocol import load_study

run = ParticipantRun.begin(load_study("grid"), sys.argv[1], "P01")
run.instructions_shown(run.next_step())
step = run.next_step()
recording = open_trial(run, step, "bot:good")
take = recording.start()
run.trial_started(step, take.path)
recording.tick()
print(take.path.name, step.key, flush=True)
os.kill(os.getpid(), signal.SIGKILL)
"""


def test_a_trial_cut_off_mid_take_is_kept_recovered_and_run_again(tmp_path):
    """The crash inside a trial, made exact: the take's file open, one step written."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    child = subprocess.run(
        [sys.executable, "-c", MID_TAKE, str(tmp_path)], env=env, capture_output=True, text=True
    )
    assert child.returncode == -signal.SIGKILL, child.stderr
    name, key = child.stdout.split()
    study = load_study("grid")
    resumed = ParticipantRun.begin(study, tmp_path, "P01", resume=True)
    assert resumed.next_step().key == key
    (interrupted,) = resumed.log.of_type("trial_interrupted")
    assert interrupted["file"] == f"sessions/{name}" and interrupted["outcome"] == "recovered"
    assert interrupted["steps"] == 1
    from peg_studio.study.pilot import run_pilot

    run_pilot(resumed, "bot:good", say=lambda _: None)
    resumed.close()
    records = _check_complete(study, tmp_path)
    assert sum(r["step"] == key for r in records if r["type"] == "trial_ended") == 1


def test_a_file_the_crash_left_empty_is_kept_listed_and_the_trial_run_again(tmp_path, capsys):
    """Killed between creating the take's file and writing its header: an empty file that no
    record names. It belongs to the trial that was starting; the export lists it, excluded."""
    study = load_study("grid")
    run = ParticipantRun.begin(study, tmp_path, "P01")
    run.instructions_shown(run.next_step())
    pending = run.next_step()
    run.close()
    empty = run.sessions_dir / "grid-5x5-P01-20261217T000000Z-1.pegs"
    empty.parent.mkdir(parents=True)
    empty.touch()
    resumed = ParticipantRun.begin(study, tmp_path, "P01", resume=True)
    (interrupted,) = resumed.log.of_type("trial_interrupted")
    assert interrupted["step"] == pending.key and interrupted["outcome"] == "empty"
    from peg_studio.study.pilot import run_pilot

    run_pilot(resumed, "bot:good", say=lambda _: None)
    resumed.close()
    _check_complete(study, tmp_path)
    out = tmp_path / "export"
    assert main(["study", "export", "grid", "--data", str(tmp_path), "--out", str(out)]) == 0
    assert main(["check", "--quiet", str(out)]) == 0
    from peg_studio.study.export import dataset_sessions

    assert len(dataset_sessions([out], include_practice=True, include_excluded=True)) == 30
