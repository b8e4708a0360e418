"""Unlucky faults: a disk full at a take's creation, a wall clock set back during a take, NaN
in a recording, a link that would make `check --recover` write out of its folder."""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
from datetime import datetime, timedelta

import pytest
from session_helpers import record_grid_session

from peg_studio.cli import main
from peg_studio.session import read_session, writer


def _no_file_growth() -> None:
    """In the child: any write that grows a file fails (EFBIG), as on a full disk."""
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (0, 0))


def test_a_take_that_cannot_write_its_header_leaves_no_empty_file(tmp_path):
    completed = subprocess.run(
        [sys.executable, "-m", "peg_studio", "record", "--task", "grid-5x5", "--input",
         "bot:good", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=300, preexec_fn=_no_file_growth, check=False,
    )  # fmt: skip
    assert completed.returncode == 1
    assert "cannot write the session" in completed.stderr
    assert "Traceback" not in completed.stderr
    assert list(tmp_path.iterdir()) == []


def test_check_says_what_to_do_with_an_empty_session_file(tmp_path, capsys):
    (tmp_path / "empty.pegs").write_bytes(b"")
    assert main(["check", str(tmp_path)]) == 1
    assert "delete it" in capsys.readouterr().out


def test_a_wall_clock_set_back_keeps_the_end_after_the_start_and_check_says_so(
    tmp_path, monkeypatch, capsys
):
    class ClockSetBack(datetime):
        """The wall clock, an hour behind from now on (the take's start time is taken first)."""

        calls = 0

        @classmethod
        def now(cls, tz=None):
            cls.calls += 1
            moment = datetime.now(tz)
            return moment - timedelta(hours=1) if cls.calls > 1 else moment

    monkeypatch.setattr(writer, "datetime", ClockSetBack)
    session = record_grid_session(tmp_path, seed=1)
    footer = json.loads(session.path.read_bytes().rstrip(b"\n").rsplit(b"\n", 1)[1])
    assert footer["end_time"] >= session.header["start_time"]
    assert footer["clock_jump_s"] == pytest.approx(-3600, abs=5)
    assert read_session(session.path).clock_jump_s == pytest.approx(-3600, abs=5)
    assert main(["check", str(session.path)]) == 0
    assert "wall clock was moved by -3600 s" in capsys.readouterr().out


def test_nan_in_a_session_is_reported_by_check(tmp_path, capsys):
    session = record_grid_session(tmp_path, seed=2)
    lines = session.path.read_bytes().split(b"\n")
    step = json.loads(lines[3])
    step["signals"]["d_goal"] = float("nan")
    lines[3] = json.dumps(step, separators=(",", ":")).encode()
    session.path.write_bytes(b"\n".join(lines))
    assert main(["check", str(session.path)]) == 0
    out = capsys.readouterr().out
    assert "signal d_goal is NaN at 1 sample (first: sample 2)" in out


def test_check_recover_does_not_write_through_a_link_out_of_the_folder(tmp_path, capsys):
    outside = record_grid_session(tmp_path / "elsewhere", seed=3)
    text = outside.path.read_bytes()
    torn = text[: text.rstrip(b"\n").rfind(b"\n") + 1]  # the footer gone: a truncated take
    outside.path.write_bytes(torn)
    shared = tmp_path / "shared"
    shared.mkdir()
    os.symlink(outside.path, shared / "link.pegs")
    assert main(["check", "--recover", str(shared)]) == 1
    assert "outside its folder: not recovered" in capsys.readouterr().out
    assert outside.path.read_bytes() == torn
