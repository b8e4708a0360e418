"""A read-only sessions folder (a shared or archived one) is scored, learned from and trained
on from the text: no cache is written, nothing fails, the commands say what they did.

As root a folder's permissions stop nothing, so the folder is made read-only as a mount
would make it: a read-only bind mount in a mount namespace of the command's own (where
writing fails with EROFS, as it does on a read-only file system); otherwise by its
permissions (EACCES).
"""

from __future__ import annotations

import os
import stat
import subprocess
import sys

import pytest
from session_helpers import record_grid_session

from peg_studio.session.cache import cache_path


def _run_read_only(folder, *argv: str) -> subprocess.CompletedProcess[str]:
    """`peg-studio ARGV` (or, after "-c", a Python program) with `folder` read-only."""
    command = [sys.executable, *(argv if argv[0] == "-c" else ["-m", "peg_studio", *argv])]
    if os.geteuid() == 0:
        mount = 'mount --bind -o ro "$0" "$0" && exec "$@"'
        command = ["unshare", "--mount", "sh", "-c", mount, str(folder), *command]
    else:
        for path in (*folder.iterdir(), folder):
            path.chmod(path.stat().st_mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))
    return subprocess.run(command, capture_output=True, text=True, timeout=600, check=False)


@pytest.fixture
def read_only_takes(tmp_path):
    folder = tmp_path / "shared"
    sessions = [record_grid_session(folder, seed=seed) for seed in (1, 2, 3)]
    for session in sessions:
        cache_path(session.path).unlink()
    yield folder, sessions
    folder.chmod(0o755)


def test_score_reads_a_read_only_folder_from_the_text(read_only_takes):
    folder, sessions = read_only_takes
    completed = _run_read_only(folder, "score", str(folder))
    assert completed.returncode == 0, completed.stderr
    assert "Traceback" not in completed.stderr
    assert all(str(session.path) in completed.stdout for session in sessions)
    assert not list(folder.glob("*.pegc")) and not list(folder.glob(".*"))


def test_learn_and_train_read_a_read_only_folder(read_only_takes, tmp_path):
    folder, _ = read_only_takes
    learned = _run_read_only(folder, "learn", str(folder), "--out", str(tmp_path / "learn"))
    assert learned.returncode == 0, learned.stderr
    assert (tmp_path / "learn" / "graph.json").is_file()
    trained = _run_read_only(folder, "train", str(folder), "--out", str(tmp_path / "train"))
    assert trained.returncode == 0, trained.stderr
    assert (tmp_path / "train" / "policy.npz").is_file()


STUDIO_CATALOG = """
import sys
from pathlib import Path
from peg_studio.tasks import load_task
from peg_studio.ui.catalog import load_catalog
catalog = load_catalog(load_task("grid-5x5"), [Path(sys.argv[1])])
print(len(catalog.usable), sum(bool(entry.error) for entry in catalog.entries))
"""


def test_the_studio_lists_the_sessions_of_a_read_only_folder(read_only_takes):
    folder, sessions = read_only_takes
    completed = _run_read_only(folder, "-c", STUDIO_CATALOG, str(folder))
    assert completed.returncode == 0, completed.stderr
    assert completed.stdout.split() == [str(len(sessions)), "0"]
