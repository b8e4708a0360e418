"""The CLI when its reader goes away (`peg-studio ... | head`): quiet, no traceback."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from peg_studio.cli import EXIT_BROKEN_PIPE


@pytest.mark.parametrize("extra", [[], ["--json"]], ids=["short output", "long output"])
def test_a_closed_pipe_ends_quietly(extra):
    read_end, write_end = os.pipe()
    os.close(read_end)  # the reader is gone before the first line is written
    try:
        completed = subprocess.run(
            [sys.executable, "-m", "peg_studio", "tasks", *extra],
            stdout=write_end,
            stderr=subprocess.PIPE,
            text=True,
            check=False,
        )
    finally:
        os.close(write_end)
    assert completed.returncode == EXIT_BROKEN_PIPE
    assert completed.stderr == ""
