"""The grid pipeline as the studio runs it: record, score, learn the graph, train, evaluate.

    .venv/bin/python bench/bench_grid_pipeline.py [--repeats 5] [--demos 5] [--seed 0]

For each default grid task (grid-5x5 and grid-8x8, on their own maps and
slips): record `--demos` demonstrations by the careful clicker through the
product's recorder and read them back, then `train_policy` with the learned
graph, which scores them with the task's STL specs, learns the performance
graph, turns the scores into rewards, trains Double-Q with the default budget,
runs the greedy evaluation trials and saves the policy: what the Train screen
runs. Every phase is timed in wall and CPU seconds; the median of `--repeats`
runs (each in a fresh temporary folder, after one warm-up run) is printed.

Target (issue 19): the whole pipeline under 1 s per task.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core, as the target says

import argparse
import statistics
import tempfile
import time
from pathlib import Path

TASKS = ("grid-5x5", "grid-8x8")
TARGET_S = 1.0


def run_once(task_name: str, demos: int, seed: int) -> dict[str, tuple[float, float]]:
    """One record + train of `task_name`; (wall, CPU) seconds per phase and in total."""
    from peg_studio.experiments.grid import record_grid_demonstrations
    from peg_studio.tasks import load_task
    from peg_studio.worlds.training import TrainRequest, train_policy

    task = load_task(task_name)
    times: dict[str, tuple[float, float]] = {}
    with tempfile.TemporaryDirectory(prefix="peg-bench-grid-") as scratch:
        folder = Path(scratch)
        wall, cpu = time.perf_counter(), time.process_time()
        env = task.make_env()
        sessions = record_grid_demonstrations(
            task, env, demos, seed=seed, out_dir=folder / "sessions"
        )
        env.close()
        times["record"] = (time.perf_counter() - wall, time.process_time() - cpu)
        wall, cpu = time.perf_counter(), time.process_time()
        train_policy(task, sessions, TrainRequest(seed=seed), folder / "policy")
        times["score + learn + train + evaluate"] = (
            time.perf_counter() - wall,
            time.process_time() - cpu,
        )
    times["total"] = (
        sum(w for w, _ in times.values()),
        sum(c for _, c in times.values()),
    )
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--demos", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    for task_name in TASKS:
        run_once(task_name, args.demos, args.seed)  # warm-up: imports, first-call caches
        runs = [run_once(task_name, args.demos, args.seed) for _ in range(args.repeats)]
        print(f"{task_name}: {args.demos} demonstrations, median of {args.repeats} runs")
        for phase in runs[0]:
            wall = statistics.median(r[phase][0] for r in runs)
            cpu = statistics.median(r[phase][1] for r in runs)
            print(f"  {phase:34s} wall {wall:6.3f} s  CPU {cpu:6.3f} s")
        cpu_total = statistics.median(r["total"][1] for r in runs)
        verdict = "met" if cpu_total < TARGET_S else "NOT met"
        print(f"  target: under {TARGET_S:g} s (CPU, one core): {verdict}")


if __name__ == "__main__":
    main()
