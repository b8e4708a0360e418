"""Regenerate the bundled example sessions in assets/examples/ from the synthetic demonstrators.

Every task gets good and bad takes (and a noisy one), recorded headless exactly as
`peg-studio record` records them, so each file's operator says "synthetic:NAME".
Run from the repository root:

    .venv/bin/python tools/make_examples.py

The old example sessions (and their caches) are removed first.
"""

from __future__ import annotations

import contextlib
import io
import sys

from peg_studio.cli import main
from peg_studio.paths import EXAMPLES_DIR
from peg_studio.session import SESSION_SUFFIX
from peg_studio.session.cache import CACHE_SUFFIX
from peg_studio.tasks import list_tasks

TAKES = (("good", 1), ("good", 2), ("noisy", 3), ("bad", 4))
"""(demonstrator, seed) recorded for every task."""


def make_examples() -> list[str]:
    for old in [*EXAMPLES_DIR.glob(f"*{SESSION_SUFFIX}"), *EXAMPLES_DIR.glob(f"*{CACHE_SUFFIX}")]:
        old.unlink()
    written = []
    for task in list_tasks():
        for bot, seed in TAKES:
            args = ["record", "--task", task.name, "--input", f"bot:{bot}", "--seed", str(seed)]
            printed = io.StringIO()
            with contextlib.redirect_stdout(printed):
                status = main([*args, "--out", str(EXAMPLES_DIR)])
            if status != 0:
                sys.exit(f"recording {task.name} with bot:{bot} failed (exit {status})")
            written.append(printed.getvalue().strip())
    for cache in EXAMPLES_DIR.glob(f"*{CACHE_SUFFIX}"):
        cache.unlink()
    return written


if __name__ == "__main__":
    for path in make_examples():
        print(path)
