"""Regenerate the bundled example sessions in assets/examples/ from the synthetic demonstrators.

Every task gets good and bad takes (and a noisy one), recorded headless exactly as
`peg-studio record` records them, so each file's operator says "synthetic:NAME".
Run from the repository root, for every task or only the tasks named:

    .venv/bin/python tools/make_examples.py [TASK ...]

The old example sessions of those tasks (and their caches) are removed first.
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


def make_examples(task_names: list[str] | None = None) -> list[str]:
    tasks = [task for task in list_tasks() if not task_names or task.name in task_names]
    unknown = sorted(set(task_names or ()) - {task.name for task in tasks})
    if unknown:
        sys.exit(f"unknown task(s) {', '.join(unknown)}; see `peg-studio tasks`")
    for task in tasks:
        for suffix in (SESSION_SUFFIX, CACHE_SUFFIX):
            for old in EXAMPLES_DIR.glob(f"{task.name}-synthetic_*{suffix}"):
                old.unlink()
    written = []
    for task in tasks:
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
    for path in make_examples(sys.argv[1:]):
        print(path)
