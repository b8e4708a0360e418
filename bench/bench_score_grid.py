"""Batch re-scoring of many short grid sessions: read + score, cold and warm, against rtamt.

    .venv/bin/python bench/bench_score_grid.py [--sessions 2000] [--repeats 5] [--keep DIR]

1. Records `--sessions` grid-15x15 demonstrations of 15-40 steps with the
   product's own recorder, driven by the synthetic demonstrators (good,
   careful and noisy in turn, seeded; an episode outside 15-40 steps is
   dropped and the next seed tried), into a temporary folder (or `--keep`).
2. Times `score_paths` over the folder, what `peg-studio score` runs, with one
   worker, each run in a fresh interpreter (so nothing is warm but the
   operating system's file cache): cold, every ``.pegc`` cache removed first
   (each file's text is parsed and validated, and its cache written), and
   warm (the caches valid, as the recorder leaves them). The clock starts
   once the interpreter is up and the scoring module imported (that import is
   timed apart) and stops when the ranking is done; wall and CPU time both,
   as the machine may be shared. The whole `peg-studio score --format json`
   command is timed too, from its launch.
3. Scores the same sessions with rtamt (the reference STL implementation, pure
   Python; each spec parsed once per ``T_goal``; the sessions read by our
   reader, from their text and from their caches) on `--rtamt-sessions` of
   them, checks that both give the same robustness, and prints the ratio of
   the rates, cold to cold and warm to warm.

Target: >= 5,000 sessions per second on one core, warm.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core, as the target says

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

TASK = "grid-15x15"
STEPS = (15, 40)
DEMONSTRATORS = ("good", "careful", "noisy")
TARGET_PER_S = 5000
RTAMT_TEXT = {
    "avoid_obstacles": "always(d_obs >= 1)",
    "reach_goal": "eventually(d_goal < 1)",
    "reach_goal_fast": "eventually[0:{T_goal}](d_goal < 1)",
}


def record(folder: Path, count: int, seed: int) -> tuple[int, float]:
    """Record demonstrations until `count` have 15-40 steps; returns (episodes tried, seconds)."""
    from peg_studio.experiments.demonstrations import record_synthetic
    from peg_studio.session.cache import cache_path
    from peg_studio.tasks import load_task

    task = load_task(TASK)
    env = task.make_env()
    started = time.perf_counter()
    kept = tried = 0
    while kept < count:
        name = DEMONSTRATORS[tried % len(DEMONSTRATORS)]
        (session,) = record_synthetic(task, env, [name], seed=seed + tried, out_dir=folder)
        tried += 1
        if STEPS[0] <= session.steps <= STEPS[1]:
            kept += 1
        else:
            session.path.unlink()
            cache_path(session.path).unlink(missing_ok=True)
    return tried, time.perf_counter() - started


def _score_child(folder: str) -> None:
    """One measurement, in a fresh interpreter: import, then read and score the folder."""
    started = time.perf_counter()
    from peg_studio.learn.scoring import score_paths

    imported = time.perf_counter()
    cpu = time.process_time()
    result = score_paths([folder], workers=1)
    done = time.perf_counter()
    cpu = time.process_time() - cpu
    if result.errors:
        raise SystemExit(f"scoring failed: {result.errors[0]}")
    print(
        json.dumps(
            {
                "import_s": imported - started,
                "score_s": done - imported,
                "cpu_s": cpu,
                "sessions": len(result.sessions),
                "steps": sum(line.steps for line in result.sessions),
            }
        )
    )


def remove_caches(folder: Path) -> None:
    for cached in folder.glob("*.pegc"):
        cached.unlink()


def child_environment() -> dict[str, str]:
    """This environment, but with bytecode caching on, as a user's interpreter has it: without,
    every fresh interpreter compiles each module it imports before doing anything."""
    return {key: value for key, value in os.environ.items() if key != "PYTHONDONTWRITEBYTECODE"}


def measure(folder: Path, repeats: int, *, cold: bool) -> dict:
    """The fastest of `repeats` fresh-interpreter runs (the machine is shared), and the median."""
    runs = []
    for _ in range(repeats):
        if cold:
            remove_caches(folder)
        command = [sys.executable, __file__, "_score", str(folder)]
        completed = subprocess.run(
            command, check=True, capture_output=True, text=True, env=child_environment()
        )
        runs.append(json.loads(completed.stdout))
    best = min(runs, key=lambda run: run["score_s"])
    best["median_score_s"] = float(np.median([run["score_s"] for run in runs]))
    best["best_cpu_s"] = min(run["cpu_s"] for run in runs)
    return best


def time_cli(folder: Path, repeats: int) -> float:
    """Best wall time of the whole `peg-studio score` command, interpreter start included."""
    command = [sys.executable, "-m", "peg_studio", "score", str(folder), "--format", "json"]
    best = float("inf")
    for _ in range(repeats):
        started = time.perf_counter()
        # Run from the folder: `-m` puts the working directory first on the path.
        subprocess.run(
            command, check=True, capture_output=True, cwd=folder, env=child_environment()
        )
        best = min(best, time.perf_counter() - started)
    return best


def rtamt_rates(paths: list[Path]) -> tuple[float, float, float]:
    """rtamt's sessions per second reading the sessions from their text and from their caches
    (with our reader: rtamt has none), and its largest difference from our robustness."""
    import rtamt

    from peg_studio.learn.scoring import score_paths
    from peg_studio.session import read_session
    from peg_studio.tasks import load_task

    task = load_task(TASK)
    ours = {line.path: line.specs for line in score_paths(paths).sessions}
    monitors: dict[tuple[str, int], object] = {}
    difference = 0.0
    rates = []
    for use_cache in (False, True):
        started = time.perf_counter()
        for path in paths:
            session = read_session(path, use_cache=use_cache)
            t_goal = int(session.params.get("T_goal", 0))
            data = {"time": list(range(len(session.sim_time)))}
            data.update({name: session.signals[name].tolist() for name in ("d_obs", "d_goal")})
            for spec in task.specs:
                monitor = monitors.get((spec.name, t_goal))
                if monitor is None:
                    monitor = rtamt.StlDiscreteTimeSpecification()
                    for name in ("d_obs", "d_goal"):
                        monitor.declare_var(name, "float")
                    monitor.spec = RTAMT_TEXT[spec.name].format(T_goal=t_goal)
                    monitor.parse()
                    monitors[spec.name, t_goal] = monitor
                value = monitor.evaluate(data)[0][1]
                difference = max(difference, abs(value - ours[str(path)][spec.name][0]))
        rates.append(len(paths) / (time.perf_counter() - started))
    return rates[0], rates[1], difference


def report(label: str, run: dict) -> float:
    """Print one measurement; returns its rate (sessions per second of wall time)."""
    rate = run["sessions"] / run["score_s"]
    print(
        f"{label}: {run['sessions']} sessions ({run['steps']:,} steps) read and scored in "
        f"{1e3 * run['score_s']:.0f} ms (median {1e3 * run['median_score_s']:.0f} ms; "
        f"{1e3 * run['best_cpu_s']:.0f} ms of CPU) = {rate:,.0f} sessions/s "
        f"({run['sessions'] / run['best_cpu_s']:,.0f} per CPU second); import "
        f"{1e3 * run['import_s']:.0f} ms; "
        f"{'meets' if rate >= TARGET_PER_S else 'MISSES'} the {TARGET_PER_S:,}/s target"
    )
    return rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sessions", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=5, help="runs per measurement (best)")
    parser.add_argument("--rtamt-sessions", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--keep", type=Path, help="write (or reuse) the sessions in this folder")
    args = parser.parse_args()
    folder = args.keep or Path(tempfile.mkdtemp(prefix="peg-bench-grid-"))
    folder.mkdir(parents=True, exist_ok=True)
    try:
        from peg_studio.session import iter_session_paths

        existing = len(list(iter_session_paths([folder])))
        if existing < args.sessions:
            tried, seconds = record(folder, args.sessions - existing, args.seed + existing)
            print(
                f"recorded {args.sessions - existing} {TASK} sessions of {STEPS[0]}-{STEPS[1]} "
                f"steps ({tried} episodes) in {seconds:.1f} s"
            )
        files = sorted(iter_session_paths([folder]))
        if len(files) != args.sessions:
            raise SystemExit(f"{folder} holds {len(files)} sessions, not {args.sessions}")
        cold = report("cold (no caches)", measure(folder, args.repeats, cold=True))
        warm = report("warm (valid caches)", measure(folder, args.repeats, cold=False))
        cli = time_cli(folder, args.repeats)
        print(
            f"peg-studio score --format json, launch to exit: {1e3 * cli:.0f} ms = "
            f"{len(files) / cli:,.0f} sessions/s"
        )
        sample = files[: args.rtamt_sessions]
        rtamt_cold, rtamt_warm, difference = rtamt_rates(sample)
        print(
            f"rtamt on {len(sample)} of them, read by our reader: {rtamt_cold:,.0f} sessions/s "
            f"from the text, {rtamt_warm:,.0f} from the caches; ours is {cold / rtamt_cold:.2g}x "
            f"that cold and {warm / rtamt_warm:.2g}x warm; largest |rho difference| "
            f"{difference:.1e}"
        )
    finally:
        if args.keep is None:
            shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "_score":
        _score_child(sys.argv[2])
    else:
        main()
