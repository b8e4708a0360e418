"""`peg-studio export minari`: sessions as a Minari dataset (`peg_studio.datasets`).

One episode per session, with the env's terminations and truncations, the STL signals as
infos, and the task, specs, operators, scores and ranks in the metadata; written under
Minari's datasets folder (`MINARI_DATASETS_PATH`, default ~/.minari/datasets).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HELP = "write sessions as a standard dataset (Minari)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    formats = parser.add_subparsers(dest="format", metavar="FORMAT", required=True)
    minari = formats.add_parser(
        "minari", help="a Minari dataset (pip install 'peg-studio[minari]')"
    )
    minari.add_argument(
        "paths", nargs="+", metavar="SESSIONS", help="session files or folders (recursively)"
    )
    minari.add_argument(
        "--dataset-id",
        required=True,
        metavar="ID",
        help="Minari's (namespace/)name-vN, e.g. peg_studio/grid-8x8/human-v0",
    )
    minari.add_argument(
        "--task", metavar="T", help="task to score them against (default: their own)"
    )
    minari.add_argument(
        "--graph", metavar="FILE", type=Path, help="performance graph JSON for scores and ranks"
    )
    minari.add_argument(
        "--reward-model",
        metavar="FILE",
        type=Path,
        help="rewards from a trained reward model (car_reward.pt) instead of the env's",
    )
    minari.add_argument(
        "--include-discarded", action="store_true", help="export discarded sessions too"
    )
    minari.add_argument(
        "--include-incomplete", action="store_true", help="export incomplete sessions too"
    )


def run(args: argparse.Namespace) -> int:
    from peg_studio.datasets import export_minari
    from peg_studio.progress import TerminalProgress

    reward = None
    if args.reward_model is not None:
        from peg_studio.learn.car_reward_model import CarRewardModel

        reward = CarRewardModel.load(args.reward_model).predict_signals
    graph = "manual"
    if args.graph is not None:
        from peg_studio.learn.graph import load_graph

        graph = load_graph(args.graph)
    exported = export_minari(
        args.paths,
        args.dataset_id,
        task=args.task,
        graph=graph,
        reward=reward,
        include_discarded=args.include_discarded,
        include_incomplete=args.include_incomplete,
        progress=TerminalProgress(sys.stderr),
    )
    for path, reason in exported.skipped:
        print(f"skipped {path}: {reason}", file=sys.stderr)
    count = len(exported.sessions)
    print(f"wrote {exported.dataset_id} ({count} episodes) to {exported.path}")
    return 0
