"""`peg-studio train`: a policy from recorded sessions.

Grid tasks: PeGLearn's graph (or `--graph FILE`, or `--manual` for the task's
DAG) -> ramp rewards -> modified Double Q-learning; writes `policy.npz` (the
two Q tables), `policy.json` (what it was trained on) and `graph.json`. Car
tasks: the learned reward model and PPO (`train_car_policy`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from peg_studio.commands import whole_number

if TYPE_CHECKING:
    from peg_studio.tasks import Task

HELP = "train a policy from sessions (grid: Double-Q on PeGLearn rewards; car: PPO)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("paths", nargs="+", metavar="PATH", help="session files or folders")
    parser.add_argument("--task", metavar="T", help="task name or file (default: the sessions')")
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--graph", metavar="FILE", type=Path, help="use this graph.json as is")
    which.add_argument("--manual", action="store_true", help="use the task's manual DAG")
    parser.add_argument("--out", metavar="DIR", type=Path, required=True, help="output folder")
    parser.add_argument("--seed", type=whole_number(0), default=0, help="training seed (default 0)")
    parser.add_argument(
        "--episodes", type=whole_number(1), help="grid: Double-Q episodes (default: 50 per state)"
    )
    parser.add_argument(
        "--reward-mode",
        choices=("progress", "first_visit"),
        default="progress",
        help="grid: how ramp rewards are paid (default progress; first_visit is the paper's)",
    )
    parser.add_argument(
        "--aggregate",
        choices=("max", "mean"),
        help="grid: combine demonstrations through a state by max or mean "
        "(default: the learners' GRID_AGGREGATE, max)",
    )
    parser.add_argument(
        "--timesteps", type=whole_number(1), help="car: PPO timesteps (default 1e6)"
    )


def run(args: argparse.Namespace) -> int:
    from peg_studio.errors import PegError
    from peg_studio.tasks import load_task

    sessions, bad = _read_sessions(args.paths)
    if not sessions:
        raise PegError("no session could be read; nothing to train on")
    task = load_task(args.task or sessions[0].task_name)
    others = sorted({s.task_name for s in sessions if s.task_name != task.name})
    if others:
        raise PegError(
            f"sessions of tasks {others} given for task {task.name!r}; train one task at a time"
        )
    if task.kind == "grid":
        _train_grid(args, task, sessions)
    else:
        _train_car(args, task, sessions)
    return 1 if bad else 0


def _read_sessions(paths):
    from peg_studio.errors import PegError
    from peg_studio.session import iter_session_paths, read_session

    sessions, bad = [], 0
    for path in iter_session_paths(paths):
        try:
            session = read_session(path)
        except PegError as error:
            print(f"peg-studio train: error: {error}", file=sys.stderr)
            bad += 1
            continue
        if session.outcome == "discarded":
            print(f"peg-studio train: skipped {path}: discarded", file=sys.stderr)
            continue
        sessions.append(session)
    return sessions, bad


def _train_grid(args, task: Task, sessions) -> None:
    from peg_studio.learn.graph import load_graph
    from peg_studio.learn.grid_policy import (
        GRID_AGGREGATE,
        grid_env_for_sessions,
        save_grid_policy,
        train_grid_policy,
    )
    from peg_studio.learn.rl.double_q import DoubleQConfig
    from peg_studio.progress import TerminalProgress

    aggregate = args.aggregate or GRID_AGGREGATE
    env = grid_env_for_sessions(task, sessions)
    source = "manual" if args.manual else "learned"
    config = DoubleQConfig(episodes=args.episodes, reward_mode=args.reward_mode)
    training = train_grid_policy(
        task,
        sessions,
        env=env,
        graph=load_graph(args.graph) if args.graph else source,
        seed=args.seed,
        config=config,
        aggregate=aggregate,
        progress=TerminalProgress(),
    )
    path = save_grid_policy(
        training,
        args.out,
        task=task,
        env=env,
        sessions=sessions,
        graph=str(args.graph) if args.graph else source,
        seed=args.seed,
        aggregate=aggregate,
        phases_s=training.phases,
    )
    env.close()
    if training.warning:
        print(f"peg-studio train: warning: {training.warning}", file=sys.stderr)
    edges = ", ".join(f"{a} -> {b}" for a, b in training.graph.edges) or "none"
    print(f"graph: {edges}")
    print(f"trained on {len(sessions)} sessions in {sum(training.phases.values()):.2f} s")
    print(f"wrote {path} and {path.with_suffix('.json').name}, graph.json")


def _train_car(args, task: Task, sessions) -> None:
    from peg_studio.errors import PegError

    if args.graph or args.manual:
        raise PegError("--graph and --manual apply to grid tasks; the car scores with PeGLearn")
    try:
        from peg_studio.experiments.car import DEFAULT_TIMESTEPS
        from peg_studio.learn.car_reward import fit_car_reward
        from peg_studio.learn.rl.ppo import train_car_policy
        from peg_studio.learn.scoring import graph_scores
    except ImportError as error:
        raise PegError(f"car training is not available in this build: {error}") from None
    from peg_studio.progress import TerminalProgress

    scores = graph_scores(sessions, task).scores
    model = fit_car_reward(sessions, scores, task, seed=args.seed, progress=TerminalProgress())
    path = train_car_policy(
        task,
        reward="learned",
        reward_model=model,
        seed=args.seed,
        total_timesteps=args.timesteps or DEFAULT_TIMESTEPS,
        out_dir=args.out,
        progress=TerminalProgress(),
    )
    print(f"wrote {path}")
