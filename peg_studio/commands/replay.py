"""`peg-studio replay`: headless rollouts of a trained policy, optionally as an animated GIF.

Reports the success rate (goal reached without a hard violation), the hard
violation rate, steps and returns over `--episodes` seeded episodes, through
the task's world recipe (a grid policy is a `policy.npz` from `peg-studio
train`, a car policy a `ppo_*.pt` of weights; an SB3 zip runs code when loaded,
so it is refused unless `--trust` says the user made it). `--gif` draws the first `--gif-episodes`
episodes through the sim's canvas.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from peg_studio.commands import real_number, whole_number

HELP = "roll out a trained policy headless: success, violations, returns; optional GIF"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "model", metavar="MODEL", type=Path, help="policy.npz (grid) or ppo_*.pt (car)"
    )
    parser.add_argument("--task", metavar="T", required=True, help="task name or file")
    parser.add_argument(
        "--episodes", type=whole_number(1), default=10, help="episodes (default 10)"
    )
    parser.add_argument("--seed", type=whole_number(0), default=0, help="seed of the first episode")
    parser.add_argument(
        "--trust",
        action="store_true",
        help="load an SB3 .zip policy, which can run code: only a file you made",
    )
    parser.add_argument("--gif", metavar="FILE", type=Path, help="write an animated GIF")
    parser.add_argument(
        "--gif-episodes",
        type=whole_number(1),
        default=3,
        help="episodes drawn into the GIF (default 3)",
    )
    parser.add_argument(
        "--fps", type=real_number(0, low_open=True), default=6.0, help="GIF frames per second"
    )


def run(args: argparse.Namespace) -> int:
    from peg_studio.learn.gif import GifWriter
    from peg_studio.tasks import load_task
    from peg_studio.worlds import world_of
    from peg_studio.worlds.training import retrain_warning

    task = load_task(args.task)
    warning = retrain_warning(task, args.model)
    if warning:
        print(f"peg-studio replay: warning: {warning}", file=sys.stderr)
    rollouts = world_of(task).recipe.rollouts(
        task,
        args.model,
        episodes=args.episodes,
        seed=args.seed,
        frames=bool(args.gif),
        trust=args.trust,
    )
    for episode in range(len(rollouts.success)):
        outcome = (
            "goal"
            if rollouts.success[episode]
            else "hard violation"
            if rollouts.violations[episode]
            else "step cap"
        )
        print(
            f"episode {episode} (seed {args.seed + episode}): {outcome}, "
            f"{rollouts.steps[episode]} steps, return {rollouts.returns[episode]:g}"
        )
    if args.gif:
        gif = GifWriter(fps=args.fps)
        for episode in (rollouts.frames or [])[: args.gif_episodes]:
            for frame in episode:
                gif.add_recording(frame, rollouts.bounds, y_up=rollouts.y_up)
        saved = gif.save(args.gif)
        print(f"wrote {saved.path} ({saved.frames} frames)")
    summary = rollouts.summary()
    print(
        f"{len(rollouts.success)} episodes: success {summary['success_rate']:.0%}, "
        f"hard violations {summary['violation_rate']:.0%}, "
        f"mean steps {summary['mean_steps']:.1f}, mean return {summary['mean_return']:.3f}"
    )
    return 0
