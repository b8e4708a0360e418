"""`peg-studio experiment`: the paper's experiments, reproducible from a seed.

`grid` runs PeGLearn, the manual DAG, MaxEnt IRL, MCE IRL and the optimum on
one generated map and prints one table; `grid-sweep` repeats it over sizes,
slips and seeds and writes a markdown table and a plot; `car` runs the car
setting (`peg_studio.experiments.car.run_car_experiment`), `highway` the highway
study (`peg_studio.experiments.highway.run_highway_experiment`), `robot` the mobile-robot
setting (`peg_studio.experiments.robot.run_robot_experiment`).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from peg_studio.commands import (
    add_scaleout_arguments,
    number_list,
    real_number,
    scaleout_from_args,
    whole_number,
)

HELP = "run the paper's experiments (grid world, sweep, car, highway, robot) and print their tables"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from peg_studio.worlds.car import DEFAULT_TIMESTEPS
    from peg_studio.worlds.robot import AGENT_TIMESTEPS

    sub = parser.add_subparsers(dest="experiment", metavar="EXPERIMENT", required=True)

    grid = sub.add_parser("grid", help="one grid-world map: every method, one table")
    grid.add_argument(
        "--size", type=whole_number(2), default=8, help="grid side in cells (default 8)"
    )
    grid.add_argument(
        "--slip", type=real_number(0, 1), default=0.2, help="slip probability (default 0.2)"
    )
    grid.add_argument(
        "--demos", type=whole_number(1), default=5, help="synthetic demonstrations (default 5)"
    )
    grid.add_argument(
        "--trials", type=whole_number(1), default=100, help="evaluation episodes (default 100)"
    )
    grid.add_argument(
        "--seed", type=whole_number(0), default=0, help="seed of map, demos and training"
    )
    grid.add_argument(
        "--episodes", type=whole_number(1), help="Double-Q episodes (default: 50 per state)"
    )
    _add_demonstrator(grid)
    grid.add_argument("--json", metavar="FILE", type=Path, help="also write the summary as JSON")
    grid.set_defaults(experiment_run=_run_grid)

    sweep = sub.add_parser("grid-sweep", help="the grid experiment over sizes x slips x seeds")
    sweep.add_argument(
        "--sizes",
        type=number_list(whole_number(2), "5,8,15"),
        default=(5, 8, 15),
        help="e.g. 5,8,15",
    )
    sweep.add_argument(
        "--slips",
        type=number_list(real_number(0, 1), "0.1,0.2"),
        default=(0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8),
        help="e.g. 0.1,0.2",
    )
    sweep.add_argument(
        "--seeds", type=whole_number(1), default=5, help="seeds 0..N-1 per setting (default 5)"
    )
    sweep.add_argument(
        "--demos",
        type=number_list(whole_number(1), "5,20"),
        default=(5,),
        help="one or more counts, e.g. 5,20",
    )
    sweep.add_argument("--trials", type=whole_number(1), default=100)
    add_scaleout_arguments(sweep)
    sweep.add_argument(
        "--out", metavar="DIR", type=Path, required=True, help="writes NAME.md, .png and .json"
    )
    sweep.add_argument("--name", default="grid-sweep", help="file stem (default grid-sweep)")
    _add_demonstrator(sweep)
    sweep.set_defaults(experiment_run=_run_sweep)

    car = sub.add_parser("car", help="the car setting: learned reward vs expert reward, PPO")
    car.add_argument(
        "--demos", type=whole_number(1), default=8, help="demonstrations in total (default 8)"
    )
    car.add_argument(
        "--bad", type=whole_number(0), default=2, help="of which deliberately bad (default 2)"
    )
    car.add_argument("--seed", type=whole_number(0), default=0)
    car.add_argument(
        "--timesteps",
        type=whole_number(1),
        help=f"PPO timesteps per policy (default {DEFAULT_TIMESTEPS:,}, the car recipe's)",
    )
    car.add_argument(
        "--episodes", type=whole_number(1), default=100, help="test episodes (default 100)"
    )
    car.add_argument(
        "--seeds",
        type=whole_number(1),
        default=1,
        help="run seeds SEED..SEED+N-1, one experiment each (default 1)",
    )
    car.add_argument("--json", metavar="FILE", type=Path, help="also write the result as JSON")
    add_scaleout_arguments(car)
    car.set_defaults(experiment_run=_run_car)

    highway = sub.add_parser(
        "highway", help="the highway study: the survey analog, then learned vs expert reward, PPO"
    )
    highway.add_argument(
        "--batches", type=whole_number(1), default=3, help="survey batches of 5 drives (default 3)"
    )
    highway.add_argument(
        "--raters", type=whole_number(1), default=146, help="raters kept (default 146)"
    )
    highway.add_argument("--seed", type=whole_number(0), default=0)
    highway.add_argument(
        "--timesteps", type=whole_number(1), help="PPO timesteps per policy (default the recipe's)"
    )
    highway.add_argument(
        "--episodes", type=whole_number(1), default=100, help="test episodes (default 100)"
    )
    highway.add_argument(
        "--survey-only", action="store_true", help="run the survey, not the learning to drive"
    )
    highway.add_argument(
        "--report", metavar="STEM", type=Path, help="write STEM.md (tables) and STEM.png (plot)"
    )
    highway.add_argument("--json", metavar="FILE", type=Path, help="also write the result as JSON")
    highway.set_defaults(experiment_run=_run_highway)

    robot = sub.add_parser(
        "robot", help="the mobile robot: PPO and TQC, each on the PeGLearn and the expert reward"
    )
    robot.add_argument("--seed", type=whole_number(0), default=0)
    for agent, steps in AGENT_TIMESTEPS.items():
        robot.add_argument(
            f"--{agent}-timesteps",
            type=whole_number(1),
            help=f"{agent.upper()} timesteps per policy (default {steps:,})",
        )
    robot.add_argument(
        "--episodes", type=whole_number(1), default=100, help="test episodes (default 100)"
    )
    robot.add_argument(
        "--out", metavar="DIR", type=Path, help="keep the sessions, reward and policies here"
    )
    robot.add_argument("--json", metavar="FILE", type=Path, help="also write the result as JSON")
    robot.set_defaults(experiment_run=_run_robot)


def _add_demonstrator(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--demonstrator",
        type=_grid_clicker,
        help="the synthetic clicker that records the demonstrations "
        "(default careful; good takes shortest paths)",
    )


def _grid_clicker(name: str) -> str:
    """Checked when given, so that building the parser stays free of numpy and the sim."""
    from peg_studio.worlds.grid import WORLD

    if name not in WORLD.demonstrators:
        raise argparse.ArgumentTypeError(
            f"unknown grid clicker {name!r}; choose {', '.join(WORLD.demonstrators)}"
        )
    return name


def run(args: argparse.Namespace) -> int:
    return args.experiment_run(args)


def _write_json(path: Path | None, document: object) -> None:
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(document, indent=2) + "\n", encoding="utf-8")
        print(f"wrote {path}")


def _run_grid(args: argparse.Namespace) -> int:
    from peg_studio.experiments.grid import DEMONSTRATOR, run_grid_experiment
    from peg_studio.learn.rl.double_q import DoubleQConfig
    from peg_studio.progress import TerminalProgress

    result = run_grid_experiment(
        size=args.size,
        slip=args.slip,
        demos=args.demos,
        trials=args.trials,
        seed=args.seed,
        demonstrator=args.demonstrator or DEMONSTRATOR,
        config=DoubleQConfig(episodes=args.episodes),
        progress=TerminalProgress(),
    )
    print(result.table())
    _write_json(args.json, result.to_json())
    return 0


def _run_sweep(args: argparse.Namespace) -> int:
    from peg_studio.experiments.grid import (
        DEMONSTRATOR,
        run_grid_sweep,
        write_sweep_report,
    )
    from peg_studio.progress import TerminalProgress

    results = run_grid_sweep(
        sizes=args.sizes,
        slips=args.slips,
        seeds=tuple(range(args.seeds)),
        demonstrator=args.demonstrator or DEMONSTRATOR,
        demos=args.demos,
        trials=args.trials,
        workers=scaleout_from_args(args),
        progress=TerminalProgress(),
    )
    for path in write_sweep_report(results, args.out, name=args.name):
        print(f"wrote {path}")
    return 0


def _run_car(args: argparse.Namespace) -> int:
    from peg_studio.compute import use_one_compute_thread
    from peg_studio.errors import PegError

    try:
        from peg_studio.experiments.car import run_car_experiment, summarize
    except ImportError as error:
        raise PegError(f"the car experiment is not available in this build: {error}") from None
    from peg_studio.progress import TerminalProgress
    from peg_studio.scaleout import run_units

    if args.bad > args.demos:
        print(
            f"peg-studio experiment car: error: --bad {args.bad} exceeds --demos {args.demos}",
            file=sys.stderr,
        )
        return 2
    options = {"timesteps": args.timesteps} if args.timesteps is not None else {}
    options.update(demos=args.demos, bad=args.bad, test_episodes=args.episodes)
    use_one_compute_thread()
    scaleout = scaleout_from_args(args)
    if args.seeds == 1 and not scaleout.on_dask:
        results = [run_car_experiment(seed=args.seed, progress=TerminalProgress(), **options)]
    else:
        seeds = range(args.seed, args.seed + args.seeds)
        results = run_units(
            car_seed,
            [({**options, "seed": seed},) for seed in seeds],
            scaleout,
            progress=TerminalProgress(),
            describe=lambda unit: f"seed {unit[0]['seed']} done",
        )
    for result in results:
        print(summarize(result))
    _write_json(args.json, results[0] if args.seeds == 1 else results)
    return 0


def car_seed(options: dict) -> dict:
    """One seed of `experiment car` where the scale-out runs it (a worker process)."""
    from peg_studio.compute import use_one_compute_thread
    from peg_studio.experiments.car import run_car_experiment

    use_one_compute_thread()
    return run_car_experiment(**options)


def _run_highway(args: argparse.Namespace) -> int:
    from peg_studio.compute import use_one_compute_thread
    from peg_studio.experiments.highway import run_highway_experiment, write_report
    from peg_studio.progress import TerminalProgress

    options = {"timesteps": args.timesteps} if args.timesteps is not None else {}
    use_one_compute_thread()
    result = run_highway_experiment(
        batches=args.batches,
        raters=args.raters,
        seed=args.seed,
        test_episodes=args.episodes,
        learn=not args.survey_only,
        progress=TerminalProgress(),
        **options,
    )
    if args.report is not None:
        stem = args.report
        write_report(result, stem.with_suffix(".md"), stem.with_suffix(".png"))
    survey = result["survey"]
    for j, name in enumerate(survey["specs"]):
        print(
            f"{name}: raters {survey['raters_mean'][j]:.2f} ± {survey['raters_std'][j]:.2f}, "
            f"PeGLearn {survey['peglearn_mean'][j]:.2f} ± {survey['peglearn_std'][j]:.2f}"
        )
    for key in ("peglearn", "expert"):
        if key in result:
            row = result[key]
            print(
                f"{key}: success {row['success_rate']:.0%}, mean speed "
                f"{row['mean_speed_m_s']:.1f} m/s, trained in {row['train_seconds']:.0f} s"
            )
    _write_json(args.json, result)
    return 0


def _run_robot(args: argparse.Namespace) -> int:
    from peg_studio.compute import use_one_compute_thread
    from peg_studio.errors import PegError

    try:
        from peg_studio.experiments.robot import run_robot_experiment, summarize
    except ImportError as error:
        raise PegError(f"the robot experiment is not available in this build: {error}") from None
    from peg_studio.progress import TerminalProgress
    from peg_studio.worlds.robot import AGENT_TIMESTEPS

    timesteps = {
        agent: getattr(args, f"{agent}_timesteps") or steps
        for agent, steps in AGENT_TIMESTEPS.items()
    }
    use_one_compute_thread()
    result = run_robot_experiment(
        seed=args.seed,
        timesteps=timesteps,
        test_episodes=args.episodes,
        progress=TerminalProgress(),
        out_dir=args.out,
    )
    print(summarize(result))
    _write_json(args.json, result)
    return 0
