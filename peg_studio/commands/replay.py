"""`peg-studio replay`: headless rollouts of a trained policy, optionally as an animated GIF.

Reports the success rate (goal reached without a hard violation), the hard
violation rate, steps and returns over `--episodes` seeded episodes. A grid
policy is a `policy.npz` from `peg-studio train`; a car policy is an SB3 zip.
`--gif` draws the first `--gif-episodes` episodes through the sim's canvas.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from peg_studio.commands import real_number, whole_number

if TYPE_CHECKING:
    from peg_studio.tasks import Task

HELP = "roll out a trained policy headless: success, violations, returns; optional GIF"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", metavar="MODEL", type=Path, help="policy.npz (grid) or .zip (car)")
    parser.add_argument("--task", metavar="T", required=True, help="task name or file")
    parser.add_argument(
        "--episodes", type=whole_number(1), default=10, help="episodes (default 10)"
    )
    parser.add_argument("--seed", type=whole_number(0), default=0, help="seed of the first episode")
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
    from peg_studio.errors import PegError
    from peg_studio.tasks import load_task

    if args.episodes < 1:
        raise PegError(f"--episodes must be at least 1, got {args.episodes}")
    task = load_task(args.task)
    summary = _replay_grid(args, task) if task.kind == "grid" else _replay_car(args, task)
    print(
        f"{summary['episodes']} episodes: success {summary['success_rate']:.0%}, "
        f"hard violations {summary['violation_rate']:.0%}, "
        f"mean steps {summary['mean_steps']:.1f}, mean return {summary['mean_return']:.3f}"
    )
    return 0


def _replay_grid(args: argparse.Namespace, task: Task) -> dict:
    from peg_studio.errors import PegError
    from peg_studio.learn.gif import GifWriter
    from peg_studio.learn.rl.double_q import QPolicy
    from peg_studio.learn.rl.evaluation import evaluate_policy

    policy = QPolicy.load(args.model)
    trained_for = policy.metadata.get("task")
    if trained_for not in (None, task.name):
        raise PegError(
            f"{args.model} was trained for task {trained_for!r}, not {task.name!r}; "
            f"replay it with --task {trained_for}"
        )
    env = task.make_env(**policy.metadata.get("env_config", {}))
    gif = GifWriter(fps=args.fps) if args.gif else None

    def draw(env_, trial: int, _step: int) -> None:
        if trial < args.gif_episodes:
            gif.capture(env_)

    evaluation = evaluate_policy(
        env,
        policy.actions,
        trials=args.episodes,
        seed=args.seed,
        frame_hook=draw if gif is not None else None,
    )
    env.close()
    for trial in range(evaluation.trials):
        outcome = (
            "goal"
            if evaluation.successes[trial]
            else "hard violation"
            if evaluation.violations[trial]
            else "step cap"
        )
        print(
            f"episode {trial} (seed {args.seed + trial}): {outcome}, "
            f"{evaluation.steps[trial]} steps, return {evaluation.returns[trial]:g}"
        )
    if gif is not None:
        print(f"wrote {gif.save(args.gif)} ({len(gif.frames)} frames)")
    return evaluation.summary() | {"episodes": evaluation.trials}


def _replay_car(args: argparse.Namespace, task: Task) -> dict:
    from peg_studio.errors import PegError

    try:
        from peg_studio.learn.rl.ppo import rollout_policy
    except ImportError as error:
        raise PegError(f"car replay is not available in this build: {error}") from None
    from peg_studio.learn.gif import GifWriter

    report = rollout_policy(
        args.model, task, episodes=args.episodes, seed=args.seed, frames=bool(args.gif)
    )
    for index in range(len(report.success)):
        outcome = (
            "goal"
            if report.success[index]
            else "hard violation"
            if report.violations[index]
            else "step cap"
        )
        print(
            f"episode {index}: {outcome}, {int(report.steps[index])} steps, "
            f"return {float(report.returns[index]):.3f}"
        )
    if args.gif:
        env = task.make_env()
        bounds = env.unwrapped.world_bounds
        y_up = bool(getattr(env.unwrapped, "world_y_up", False))
        env.close()
        gif = GifWriter(fps=args.fps, pixels_per_unit=20.0)
        for episode in (report.frames or [])[: args.gif_episodes]:
            for frame in episode:
                gif.add_recording(frame, bounds, y_up=y_up)
        print(f"wrote {gif.save(args.gif)} ({len(gif.frames)} frames)")
    return report.summary()
