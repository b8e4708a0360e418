"""The session format: recording a real env, reading back, cache, versions, pause, discard."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np
import pytest
from session_helpers import assert_same_session, record_grid_session, resimulate

import peg_studio
from peg_studio.errors import PegError, SessionFormatError
from peg_studio.session import (
    FORMAT_VERSION,
    SessionRecorder,
    SessionWriter,
    iter_session_paths,
    read_session,
    recover_session,
    safe_name_part,
)
from peg_studio.session.cache import cache_path
from peg_studio.session.model import thaw
from peg_studio.tasks import load_task

FIXTURES = Path(__file__).parent / "fixtures"


def test_recording_a_real_env_reads_back_everything(tmp_path):
    recorded = record_grid_session(tmp_path, seed=3)
    text_read = read_session(recorded.path, use_cache=False)
    cached_read = read_session(recorded.path)
    assert_same_session(recorded, text_read)
    assert_same_session(recorded, cached_read)
    header = text_read.header
    task = load_task("grid-5x5")
    assert header["version"] == FORMAT_VERSION and header["app_version"] == peg_studio.__version__
    assert header["task"]["name"] == "grid-5x5" and header["task"]["file_hash"] == task.file_hash
    assert header["env"]["id"] == "peg_studio/GridWorld-v0"
    assert header["env"]["config"]["nrow"] == 5 and header["seed"] == 3
    assert len(header["map"]) == 5 and header["params"]["T_goal"] > 0
    assert header["operator"] == "synthetic:good" and header["input_device"] == "bot:good"
    assert header["start_time"].endswith("Z")
    n = text_read.steps
    assert n > 0 and text_read.observations.shape == (n + 1,) and text_read.actions.shape == (n,)
    assert set(text_read.signals) == {"d_obs", "d_goal", "t", "x", "y"}
    assert text_read.signals["d_goal"].shape == (n + 1,)
    assert np.array_equal(text_read.sim_time, np.arange(n + 1))
    assert np.all(np.diff(text_read.host_time) >= 0)
    assert text_read.raw[0]["clicked_cell"] is not None
    assert not text_read.truncated and text_read.duration_s >= 0


def test_session_arrays_and_header_are_read_only(tmp_path):
    session = read_session(record_grid_session(tmp_path).path)
    with pytest.raises(ValueError):
        session.signals["d_obs"][0] = 5.0
    with pytest.raises(TypeError):
        session.header["seed"] = 1
    with pytest.raises(AttributeError):
        session.outcome = "stopped"


def test_every_older_version_upgrades_to_the_current_one():
    current = read_session(FIXTURES / "session-v3.pegs", use_cache=False)
    assert FORMAT_VERSION == 3 and current.format_version == 3
    for version, app_version in ((1, "0.0.9"), (2, "0.1.0")):
        old = read_session(FIXTURES / f"session-v{version}.pegs", use_cache=False)
        assert old.format_version == version and old.header["version"] == 3
        assert old.header["app_version"] == app_version
        for name in current.signals:
            assert np.array_equal(old.signals[name], current.signals[name])
        assert np.array_equal(old.actions, current.actions)
        assert np.array_equal(old.observations, current.observations)
        assert thaw(old.header["env"]) == thaw(current.header["env"])
        assert (old.outcome, old.pauses) == (current.outcome, current.pauses)
        assert len(old.raw) == old.steps
        assert all(raw == {} if version == 1 else "clicked_cell" in raw for raw in old.raw)


def test_a_car_session_recorded_with_the_old_steering_sign_resimulates_as_recorded(tmp_path):
    """Version 2's car turned left for positive steering: its fixture, re-simulated after the
    upgrade, drives the recorded path; the same file read as version 3 drives the mirror."""
    fixture = FIXTURES / "session-v2-car.pegs"
    upgraded = read_session(fixture, use_cache=False)
    assert upgraded.format_version == 2 and upgraded.header["env"]["id"] == "peg_studio/Car2D-v0"
    replayed = resimulate(upgraded)
    for name, recorded in upgraded.signals.items():
        assert np.allclose(replayed[name], recorded, atol=1e-6), name
    # The car turned to the driver's right (clockwise, the heading fell), which version 2
    # recorded as negative steering: the raw device values stay so, the action and psi are
    # now positive.
    assert upgraded.signals["theta"][-1] < upgraded.signals["theta"][0] - 0.3
    assert all(raw["steering"] < 0 for raw in upgraded.raw)
    assert np.allclose(upgraded.actions[:, 1], [-raw["steering"] for raw in upgraded.raw])
    assert np.all(upgraded.actions[:, 1] > 0) and np.all(upgraded.observations[1:, 8] > 0)
    assert upgraded.header["env"]["config"]["rolling_resistance_m_s2"] == 0.0

    lines = fixture.read_text().splitlines(keepends=True)
    stamped = tmp_path / "stamped-v3.pegs"
    stamped.write_text(lines[0].replace('"version":2,', '"version":3,') + "".join(lines[1:]))
    as_is = read_session(stamped, use_cache=False)
    assert np.array_equal(as_is.actions[:, 1], -upgraded.actions[:, 1])
    assert resimulate(as_is)["theta"][-1] > upgraded.signals["theta"][0]


def test_a_cache_written_under_an_older_format_version_is_read_again(tmp_path):
    path = tmp_path / "old-car.pegs"
    path.write_bytes((FIXTURES / "session-v2-car.pegs").read_bytes())
    cached = read_session(path)
    assert cache_path(path).exists()
    fresh = cache_path(path).read_bytes()
    old_cache = fresh.replace(b'"version":3,', b'"version":2,', 1)
    assert old_cache != fresh
    cache_path(path).write_bytes(old_cache)
    assert read_session(path).header["version"] == 3
    assert np.array_equal(read_session(path).actions, cached.actions)
    assert cache_path(path).read_bytes() == fresh


def test_a_newer_version_asks_for_an_upgrade(tmp_path):
    lines = (FIXTURES / "session-v3.pegs").read_text().splitlines(keepends=True)
    header = json.loads(lines[0])
    header["version"] = FORMAT_VERSION + 1
    path = tmp_path / "future.pegs"
    path.write_text(json.dumps(header) + "\n" + "".join(lines[1:]))
    with pytest.raises(SessionFormatError, match=r"future.pegs:1: format version 4 is newer"):
        read_session(path)


def test_pause_and_resume_lose_and_repeat_no_step(tmp_path):
    task = load_task("grid-5x5")
    env = task.make_env()
    recorder = SessionRecorder.create(
        tmp_path, task=task, env=env, seed=1, operator="tester", input_device="keyboard"
    )
    actions = [2, 1, 2, 1, 2, 1]
    for index, action in enumerate(actions):
        if recorder.episode_over:
            break
        if index in (2, 4):
            recorder.pause()
            with pytest.raises(PegError, match="paused"):
                recorder.step(action)
            recorder.resume()
        recorder.step(action)
    session = recorder.close("stopped")
    read = read_session(session.path, use_cache=False)
    assert read.steps == session.steps and list(read.actions) == actions[: read.steps]
    assert [pause.step for pause in read.pauses] == [3, 5][: len(read.pauses)]
    assert all(p.resumed_at >= p.paused_at for p in read.pauses)


def test_discard_keeps_the_file_marked_discarded(tmp_path):
    task = load_task("grid-5x5")
    env = task.make_env()
    recorder = SessionRecorder.create(
        tmp_path, task=task, env=env, seed=0, operator="tester", input_device="keyboard"
    )
    recorder.step(2)
    recorder.discard()
    assert read_session(recorder.path, use_cache=False).outcome == "discarded"
    with pytest.raises(PegError, match="closed"):
        recorder.step(2)
    with pytest.raises(PegError, match="one episode"):
        recorder.reset()


def _writer(tmp_path: Path, operator: str = "tester") -> SessionWriter:
    return SessionWriter.create(
        tmp_path,
        task_name="grid-5x5",
        task_file_hash="0" * 64,
        env_id="peg_studio/GridWorld-v0",
        env_config={},
        seed=0,
        map=None,
        params={},
        operator=operator,
        input_device="keyboard",
        action_space={"dtype": "int64", "shape": []},
        observation_space={"dtype": "int64", "shape": []},
        dt=None,
        observation=0,
        signals={"x": 0.0},
    )


def test_files_are_created_exclusively_under_safe_names(tmp_path):
    first, second = _writer(tmp_path, "../../etc/pass wd"), _writer(tmp_path, "../../etc/pass wd")
    assert first.path != second.path
    for writer in (first, second):
        assert writer.path.parent == tmp_path
        assert writer.path.name.startswith("grid-5x5-etc_pass_wd-")
        writer.close("stopped")
    assert safe_name_part("", "anonymous") == "anonymous"
    assert safe_name_part("Ünïcødé name", "x") == "n_c_d_name"
    assert len(safe_name_part("a" * 500, "x")) == 40


def test_a_stale_cache_is_ignored(tmp_path):
    session = record_grid_session(tmp_path)
    assert cache_path(session.path).exists()
    lines = session.path.read_text().splitlines(keepends=True)
    step = json.loads(lines[2])
    step["signals"]["d_goal"] = 123.0
    lines[2] = json.dumps(step, separators=(",", ":")) + "\n"
    session.path.write_text("".join(lines))
    assert read_session(session.path).signals["d_goal"][1] == 123.0
    cache_path(session.path).write_bytes(b"PEGC garbage")
    assert read_session(session.path).signals["d_goal"][1] == 123.0
    rebuilt = cache_path(session.path).read_bytes()
    assert rebuilt.startswith(b"PEGC\x01")
    for cut in (len(rebuilt) // 2, len(rebuilt) - 1):
        cache_path(session.path).write_bytes(rebuilt[:cut])
        reread = read_session(session.path)
        assert reread.signals["d_goal"][1] == 123.0 and len(reread.raw) == reread.steps


def test_unsynced_data_is_synced_within_the_interval(tmp_path, monkeypatch):
    synced = []
    real_fsync = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: (synced.append(time.monotonic()), real_fsync(fd)))
    writer = SessionWriter.create(
        tmp_path,
        task_name="t",
        task_file_hash="",
        env_id="e",
        env_config={},
        seed=None,
        map=None,
        params={},
        operator="o",
        input_device="d",
        action_space={"dtype": "int64", "shape": []},
        observation_space={"dtype": "int64", "shape": []},
        dt=None,
        observation=0,
        signals={"x": 0.0},
        sync_interval_s=0.05,
    )
    before = len(synced)
    writer.write_step(sim_time=1, action=1, raw=None, reward=0, observation=1, signals={"x": 1})
    deadline = time.monotonic() + 2
    while len(synced) == before and time.monotonic() < deadline:
        time.sleep(0.01)
    assert len(synced) > before
    writer.close("stopped")


@pytest.mark.parametrize(
    ("name", "cached"),
    [
        ("a/take.pegs", "a/take.pegc"),
        ("a/take.txt", "a/take.txt.pegc"),
        ("a/take.pegs.txt", "a/take.pegs.txt.pegc"),
        ("a/.pegs", "a/.pegs.pegc"),  # a dot file has no suffix
        ("a.b/take", "a.b/take.pegc"),
    ],
)
def test_the_cache_sits_beside_its_session(name, cached):
    assert cache_path(Path(name)) == Path(cached)


def test_iter_session_paths_walks_folders_and_keeps_named_files(tmp_path):
    (tmp_path / "a" / "b").mkdir(parents=True)
    for name in ("a/2.pegs", "a/b/1.pegs", "a/notes.txt", "a/2.pegc"):
        (tmp_path / name).write_text("")
    (tmp_path / "dir.pegs").mkdir()
    named = tmp_path / "named.txt"
    found = list(iter_session_paths([tmp_path / "a", named, tmp_path / "dir.pegs"]))
    assert found == [tmp_path / "a/2.pegs", tmp_path / "a/b/1.pegs", named]


def test_iter_session_paths_yields_a_file_reached_twice_once(tmp_path):
    (tmp_path / "a" / "b").mkdir(parents=True)
    for name in ("a/1.pegs", "a/b/2.pegs"):
        (tmp_path / name).write_text("")
    given = [tmp_path / "a/b/2.pegs", tmp_path / "a", tmp_path / "a/b", tmp_path / "a/./1.pegs"]
    assert list(iter_session_paths(given)) == [tmp_path / "a/b/2.pegs", tmp_path / "a/1.pegs"]


def test_iter_session_paths_resolves_links_and_does_not_follow_linked_folders(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    (tmp_path / "a/1.pegs").write_text("")
    (tmp_path / "b/link.pegs").symlink_to(tmp_path / "a/1.pegs")
    (tmp_path / "b/own.pegs").write_text("")
    (tmp_path / "b/folder").symlink_to(tmp_path / "a", target_is_directory=True)
    found = list(iter_session_paths([tmp_path / "a", tmp_path / "b"]))
    assert found == [tmp_path / "a/1.pegs", tmp_path / "b/own.pegs"]
    assert list(iter_session_paths([tmp_path / "b"])) == [
        tmp_path / "b/link.pegs",
        tmp_path / "b/own.pegs",
    ]


def test_recover_finishes_a_dead_recorders_session_but_not_a_live_one(tmp_path):
    writer = _writer(tmp_path)
    for step in range(1, 4):
        writer.write_step(
            sim_time=step,
            action=step,
            raw={"k": step},
            reward=0,
            observation=step,
            signals={"x": step},
        )
    with pytest.raises(PegError, match="being recorded right now"):
        recover_session(writer.path)
    dead = tmp_path / "dead.pegs"
    dead.write_bytes(writer.path.read_bytes() + b'{"type":"step","i":4,"sim')
    writer.close("stopped")
    recovered = recover_session(dead)
    assert recovered.outcome == "recovered" and not recovered.truncated and recovered.steps == 3
    assert recovered.duration_s == recovered.host_time[-1] - recovered.host_time[0]
    assert dead.read_bytes().endswith(b"\n") and cache_path(dead).exists()
    assert_same_session(recovered, read_session(dead, use_cache=False))
    with pytest.raises(PegError, match="nothing to recover"):
        recover_session(dead)


def test_record_step_records_steps_the_caller_took(tmp_path):
    task = load_task("car-2d")
    env = task.make_env()
    recorder = SessionRecorder.create(
        tmp_path, task=task, env=env, seed=5, operator="tester", input_device="wheel"
    )
    action = np.array([0.5, 0.0, 1.0], dtype=np.float32)
    for _ in range(3):
        outcome = env.step(action)
        recorder.record_step(action, *outcome, raw={"axis0": 0.25})
    session = recorder.close()
    assert session.outcome == "stopped" and session.steps == 3
    assert np.allclose(session.actions, [action] * 3) and session.raw[2]["axis0"] == 0.25
    assert session.header["map"]["kind"] == "CarLayout" and session.dt == pytest.approx(0.1)
    assert np.allclose(session.sim_time, [0.0, 0.1, 0.2, 0.3])


def test_a_failed_write_leaves_no_torn_record(tmp_path, monkeypatch):
    writer = _writer(tmp_path)
    writer.write_step(sim_time=1, action=1, raw=None, reward=0, observation=1, signals={"x": 1})
    real_write = os.write

    def disk_full(fd, data):
        real_write(fd, bytes(data[:10]))
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "write", disk_full)
    with pytest.raises(
        PegError, match=r"No space left on device; everything recorded so far \(1 steps\) is saved"
    ):
        writer.write_step(sim_time=2, action=2, raw=None, reward=0, observation=2, signals={"x": 2})
    monkeypatch.setattr(os, "write", real_write)
    writer.write_step(sim_time=2, action=2, raw=None, reward=0, observation=2, signals={"x": 2})
    session = writer.close("stopped")
    assert read_session(session.path, use_cache=False).steps == 2


def test_the_writer_refuses_values_the_reader_would_reject(tmp_path):
    writer = _writer(tmp_path)
    with pytest.raises(PegError, match="cannot record step 1: action must be an integer"):
        writer.write_step(
            sim_time=1, action=0.5, raw=None, reward=0, observation=1, signals={"x": 1}
        )
    with pytest.raises(PegError, match=r"cannot record step 1: the env reported no signal \['x'\]"):
        writer.write_step(sim_time=1, action=1, raw=None, reward=0, observation=1, signals={})
    with pytest.raises(PegError, match="cannot record a value of type object"):
        writer.write_step(
            sim_time=1, action=1, raw={"a": object()}, reward=0, observation=1, signals={"x": 1}
        )
    assert read_session(writer.close("stopped").path, use_cache=False).steps == 0
