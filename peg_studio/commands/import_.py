"""`peg-studio import minari`: a Minari dataset of a compatible env as sessions of a task.

Each episode is stepped again in the task's env from its seed with its actions, through
the recorder, so the sessions carry the env's signals and can be scored, ranked and
learned from; an episode the env does not reproduce is reported and left out (exit 1).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from peg_studio.paths import DEFAULT_SESSIONS_DIR

HELP = "turn a standard dataset (Minari) into sessions of a task"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    formats = parser.add_subparsers(dest="format", metavar="FORMAT", required=True)
    minari = formats.add_parser("minari", help="a local Minari dataset, by its id")
    minari.add_argument(
        "dataset", metavar="DATASET", help="the dataset id, e.g. D4RL/door/human-v2"
    )
    minari.add_argument("--task", metavar="T", required=True, help="task name or .toml file")
    minari.add_argument(
        "--out",
        metavar="DIR",
        type=Path,
        default=None,
        help="session folder (default: the studio's, under the task's name)",
    )
    minari.add_argument(
        "--operator", help="operator of the sessions (default: the episode's, or the dataset id)"
    )


def run(args: argparse.Namespace) -> int:
    from peg_studio.datasets import import_minari
    from peg_studio.progress import TerminalProgress
    from peg_studio.tasks import load_task

    task = load_task(args.task)
    out = args.out if args.out is not None else DEFAULT_SESSIONS_DIR / task.name
    imported = import_minari(
        args.dataset, task, out, operator=args.operator, progress=TerminalProgress(sys.stderr)
    )
    for episode, reason in imported.refused:
        print(f"episode {episode} not imported: {reason}", file=sys.stderr)
    print(f"wrote {len(imported.sessions)} sessions to {out}")
    return 1 if imported.refused else 0
