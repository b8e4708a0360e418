"""SIGTERM and SIGHUP stop a command as Ctrl+C does: a take being recorded is closed with its
footer, in `peg-studio record` and in the studio; `score --workers 2` leaves no worker behind
and survives a lost worker."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from session_helpers import record_grid_session

from peg_studio.session import iter_session_paths, read_session

DEADLINE_S = 60.0
HEADLESS = {**os.environ, "SDL_VIDEODRIVER": "dummy", "SDL_AUDIODRIVER": "dummy"}


@contextlib.contextmanager
def _started(argv: list[str], **options) -> Iterator[subprocess.Popen]:
    """`peg-studio ARGV` running; killed, with its workers, if the test fails first."""
    child = subprocess.Popen(
        [sys.executable, "-m", "peg_studio", *argv],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **options,
    )  # fmt: skip
    try:
        yield child
    finally:
        if child.poll() is None:
            for pid in _children(child.pid):
                os.kill(pid, signal.SIGKILL)
            child.kill()
        child.communicate()


def _wait_for(condition, what: str) -> None:
    deadline = time.monotonic() + DEADLINE_S
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"gave up waiting for {what}")
        time.sleep(0.05)


def _steps_written(folder: Path) -> int:
    """Committed step records in the one session file of `folder` (0 before it exists)."""
    files = list(folder.glob("*.pegs"))
    return files[0].read_bytes().count(b'"type":"step"') if files else 0


def _closed_take(folder: Path, child: subprocess.Popen, number: int):
    child.send_signal(number)
    assert child.wait(timeout=DEADLINE_S) == 128 + number, child.stderr.read()
    assert signal.Signals(number).name in child.stderr.read()
    (path,) = iter_session_paths([folder])
    return read_session(path, use_cache=False)


@pytest.mark.parametrize("number", [signal.SIGTERM, signal.SIGHUP])
def test_record_closes_its_take_on_a_stop_signal(tmp_path, number):
    argv = ["record", "--task", "grid-15x15", "--input", "bot:careful", "--realtime"]
    with _started([*argv, "--out", str(tmp_path)]) as child:
        _wait_for(lambda: _steps_written(tmp_path) >= 2, "two recorded steps")
        session = _closed_take(tmp_path, child, number)
    assert not session.truncated and session.outcome == "stopped"
    assert session.steps >= 2


@pytest.mark.parametrize("number", [signal.SIGTERM, signal.SIGHUP])
def test_the_studio_closes_its_take_on_a_stop_signal(tmp_path, number):
    script = tmp_path / "two-moves.json"
    moves = [{"key": "r", "after": 2}, {"wait": "jobs"}, {"cell": [0, 1], "after": 30},
             {"wait": "jobs"}, {"cell": [0, 2], "after": 20}]  # fmt: skip
    script.write_text(json.dumps(moves))
    sessions = tmp_path / "sessions"
    argv = ["studio", "--headless", "--task", "grid-5x5", "--operator", "tester"]
    argv += ["--sessions", str(sessions), "--script", str(script), "--frames", "100000000"]
    with _started(argv, env=HEADLESS) as child:
        _wait_for(lambda: _steps_written(sessions / "grid-5x5") >= 2, "two moves recorded")
        session = _closed_take(sessions / "grid-5x5", child, number)
    assert not session.truncated and session.steps == 2


def _children(pid: int) -> list[int]:
    """The processes whose parent is `pid` (Linux /proc)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid and fields[0] != "Z":
                found.append(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _slow_folder(tmp_path: Path) -> list[str]:
    """Two short takes and one of 60,000 steps (its text, without a cache, takes seconds to
    read), so that a worker is busy when the test strikes."""
    short = [record_grid_session(tmp_path, seed=seed) for seed in (1, 2, 3)]
    lines = short[0].path.read_bytes().split(b"\n")
    header, reset, steps = lines[0], lines[1], [line for line in lines if b'"type":"step"' in line]
    step = json.loads(steps[0])
    step["i"] = 0
    template = json.dumps(step, separators=(",", ":")).replace('"i":0', '"i":%d').encode()
    body = [header, reset, *(template % index for index in range(1, 60_001))]
    (tmp_path / "long.pegs").write_bytes(b"\n".join(body) + b"\n")
    return [str(session.path) for session in short]


SCORE = ["score", "--workers", "2", "--format", "json", "--include-incomplete"]


@pytest.mark.parametrize("number", [signal.SIGKILL, signal.SIGTERM, signal.SIGHUP])
def test_score_workers_die_with_their_parent(tmp_path, number):
    _slow_folder(tmp_path)
    with _started([*SCORE, str(tmp_path)]) as child:
        _wait_for(lambda: len(_children(child.pid)) >= 2, "two workers")
        workers = _children(child.pid)
        time.sleep(0.3)
        child.send_signal(number)
        child.wait(timeout=DEADLINE_S)
        try:
            _wait_for(lambda: not any(_alive(pid) for pid in workers), "the workers to end")
        finally:
            for pid in filter(_alive, workers):
                os.kill(pid, signal.SIGKILL)


def test_a_killed_worker_costs_a_retry_not_the_batch(tmp_path):
    short = _slow_folder(tmp_path)
    with _started([*SCORE, str(tmp_path)]) as child:
        _wait_for(lambda: len(_children(child.pid)) >= 2, "two workers")
        time.sleep(0.3)
        os.kill(_children(child.pid)[0], signal.SIGKILL)
        out, err = child.communicate(timeout=DEADLINE_S * 4)
    assert "Traceback" not in err and "BrokenProcessPool" not in err
    document = json.loads(out)
    scored = {line["path"] for line in document["sessions"]}
    assert set(short) <= scored  # the lost worker's files were tried again
    assert not document["errors"], document["errors"]
