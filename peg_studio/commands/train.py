"""`peg-studio train`: a policy from recorded sessions, with the studio's own pipeline.

The task's world decides how (its recipe: `peg_studio.worlds.<name>.recipe`):
the grid trains Double-Q on ramp rewards from PeGLearn's graph (or `--graph
FILE`, or `--manual` for the task's DAG) and writes `policy.npz`,
`policy.json` and `graph.json`; the car fits its reward model and trains PPO.
Either way the policy is evaluated, the result printed, and `run.json` (the
run's configuration and result) written beside the policy. Incomplete takes
(stopped before the episode ended) are left out unless `--include-incomplete`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from peg_studio.commands import whole_number

HELP = "train a policy from sessions (grid: Double-Q on PeGLearn rewards; car: PPO)"


def _budget_help() -> dict[str, str]:
    """`--episodes` / `--timesteps` help from the worlds' own defaults (plain data, no imports)."""
    from peg_studio.worlds import all_worlds

    texts: dict[str, list[str]] = {}
    for world in all_worlds():
        learner = "/".join(agent.upper() for agent in world.agents) or world.learner
        texts.setdefault(world.budget.unit, []).append(
            f"{world.name}: {learner} {world.budget.unit} (default {world.budget.default_text})"
        )
    return {unit: "; ".join(lines) for unit, lines in texts.items()}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from peg_studio.worlds import all_worlds
    from peg_studio.worlds.training import GRAPH_AGGREGATES

    parser.add_argument("paths", nargs="+", metavar="PATH", help="session files or folders")
    parser.add_argument("--task", metavar="T", help="task name or file (default: the sessions')")
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--graph", metavar="FILE", type=Path, help="use this graph.json as is")
    which.add_argument("--manual", action="store_true", help="use the task's manual DAG")
    experts = [world.name for world in all_worlds() if "expert" in world.reward_sources]
    which.add_argument(
        "--expert",
        action="store_true",
        help=f"the world's hand-written reward ({', '.join(experts)} tasks)",
    )
    parser.add_argument("--out", metavar="DIR", type=Path, required=True, help="output folder")
    parser.add_argument("--seed", type=whole_number(0), default=0, help="training seed (default 0)")
    for unit, text in _budget_help().items():
        parser.add_argument(f"--{unit}", type=whole_number(1), help=text)
    parser.add_argument(
        "--reward-mode",
        choices=("progress", "first_visit"),
        help="grid: how ramp rewards are paid (default progress; first_visit is the paper's)",
    )
    parser.add_argument(
        "--aggregate",
        choices=("max", "mean"),
        help="grid: combine demonstrations through a state by max or mean (default max)",
    )
    choosers = [world for world in all_worlds() if world.agents]
    parser.add_argument(
        "--agent",
        choices=sorted({agent for world in choosers for agent in world.agents}),
        help="the learner, for "
        + ", ".join(f"{w.name} tasks (default {w.agents[0]})" for w in choosers),
    )
    parser.add_argument(
        "--graph-aggregate",
        choices=GRAPH_AGGREGATES,
        default=GRAPH_AGGREGATES[0],
        help="how PeGLearn combines the demonstrations' local graphs (default sum)",
    )
    parser.add_argument(
        "--hard-above-soft",
        action="store_true",
        help="put every hard specification above every soft one in the learned graph",
    )
    parser.add_argument(
        "--include-incomplete",
        action="store_true",
        help="train on incomplete sessions too (stopped before the episode ended)",
    )
    parser.add_argument(
        "--include-practice",
        action="store_true",
        help="from a study export (peg-studio study export): train on its practice trials too",
    )
    parser.add_argument(
        "--include-excluded",
        action="store_true",
        help="from a study export: train on the trials the operator excluded too",
    )


def run(args: argparse.Namespace) -> int:
    from peg_studio.compute import use_one_compute_thread
    from peg_studio.errors import PegError
    from peg_studio.progress import TerminalProgress
    from peg_studio.study.export import dataset_sessions
    from peg_studio.tasks import load_task, session_task_file
    from peg_studio.worlds import all_worlds, world_of
    from peg_studio.worlds.training import (
        RUN_RECORD,
        TrainRequest,
        read_training_sessions,
        train_policy,
    )

    use_one_compute_thread()
    paths = dataset_sessions(
        args.paths, include_practice=args.include_practice, include_excluded=args.include_excluded
    )
    found = read_training_sessions(paths, include_incomplete=args.include_incomplete)
    for line in found.errors:
        print(f"peg-studio train: error: {line}", file=sys.stderr)
    for line in found.skipped:
        print(f"peg-studio train: skipped {line}", file=sys.stderr)
    first = found.sessions[0]
    task = load_task(args.task or session_task_file(first.task_name, first.path))
    world = world_of(task)
    for other in {w.budget.unit for w in all_worlds()} - {world.budget.unit}:
        if getattr(args, other) is not None:
            raise PegError(
                f"--{other} does not apply to {world.name} tasks; "
                f"{world.learner} trains for --{world.budget.unit}"
            )
    source = "manual" if args.manual else "expert" if args.expert else "learned"
    request = TrainRequest(
        source=source,
        graph_file=args.graph,
        seed=args.seed,
        budget=getattr(args, world.budget.unit),
        graph_aggregate=args.graph_aggregate,
        hard_above_soft=args.hard_above_soft,
        options={
            name: value
            for name, value in (
                ("reward_mode", args.reward_mode),
                ("aggregate", args.aggregate),
                ("agent", args.agent),
            )
            if value is not None
        },
    )
    trained = train_policy(task, found.sessions, request, args.out, progress=TerminalProgress())
    if trained.warning:
        print(f"peg-studio train: warning: {trained.warning}", file=sys.stderr)
    if trained.graph_edges is not None:
        print(f"graph: {', '.join(f'{a} -> {b}' for a, b in trained.graph_edges) or 'none'}")
    summary = trained.evaluation
    print(
        f"trained {args.agent.upper() if args.agent else world.learner} on "
        f"{len(found.sessions)} session"
        f"{'' if len(found.sessions) == 1 else 's'}; evaluation: "
        f"success {summary['success_rate']:.0%}, hard violations {summary['violation_rate']:.0%}"
    )
    print(f"wrote {trained.path} and {', '.join([*trained.written[1:], RUN_RECORD])}")
    return 1 if found.errors else 0
