"""A session names its task; the name is looked up, never opened as a path."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

from peg_studio.cli import main
from peg_studio.errors import ConfigError
from peg_studio.learn.scoring import score_paths
from peg_studio.paths import TASKS_DIR
from peg_studio.tasks import load_task

FIXTURE = Path(__file__).parent / "fixtures" / "session-v3.pegs"


def _naming(folder: Path, task_name: str) -> Path:
    """The fixture session with its header naming `task_name`, in `folder`."""
    folder.mkdir(parents=True, exist_ok=True)
    lines = FIXTURE.read_text().splitlines(keepends=True)
    header = json.loads(lines[0])
    header["task"]["name"] = task_name
    path = folder / "named.pegs"
    path.write_text(json.dumps(header, separators=(",", ":")) + "\n" + "".join(lines[1:]))
    return path


@pytest.mark.parametrize("name", ["/dev/zero", "../../etc/passwd", "sub/grid-5x5", ".."])
def test_a_path_in_the_header_is_refused_by_score_and_check(tmp_path, capsys, name):
    session = _naming(tmp_path, name)
    result = score_paths([session])
    assert not result.sessions
    assert "is not a task name" in result.errors[0].error
    assert main(["check", str(session)]) == 0
    assert "is not a task name" in capsys.readouterr().out


def test_a_task_file_elsewhere_on_disk_is_not_used(tmp_path, monkeypatch):
    (tmp_path / "elsewhere").mkdir()
    shutil.copy(TASKS_DIR / "grid-5x5.toml", tmp_path / "elsewhere" / "mine.toml")
    monkeypatch.chdir(tmp_path / "elsewhere")
    result = score_paths([_naming(tmp_path / "shared", "mine")])
    assert "unknown task 'mine'" in result.errors[0].error


def test_a_task_file_beside_the_session_scores_it(tmp_path):
    session = _naming(tmp_path / "shared", "mine")
    shutil.copy(TASKS_DIR / "grid-5x5.toml", session.parent / "mine.toml")
    result = score_paths([session])
    assert not result.errors and result.sessions[0].task == "mine"


def test_a_fifo_beside_the_session_is_refused_not_waited_on(tmp_path):
    session = _naming(tmp_path, "mine")
    os.mkfifo(tmp_path / "mine.toml")
    result = score_paths([session])
    assert "is not a regular file" in result.errors[0].error


@pytest.mark.parametrize("special", ["/dev/zero", "fifo"])
def test_a_special_task_file_is_refused(tmp_path, special):
    if special == "fifo":
        special = tmp_path / "fifo.toml"
        os.mkfifo(special)
    with pytest.raises(ConfigError, match="is not a regular file"):
        load_task(special)
