"""Batch re-scoring throughput: read + score car sessions end to end, against rtamt.

Run: .venv/bin/python bench/bench_score.py [--sessions 1000] [--steps 3600]

1. Writes `--sessions` synthetic-but-valid car sessions of `--steps` steps with
   the real `SessionWriter` (random-walk signals, observations and actions; the
   writer also leaves each file's columnar cache) into a temporary folder.
2. Scores them with `peg_studio.learn.scoring.score_paths` against the car
   task's three specs, `--workers 1` and `--workers 2`, each in a fresh process
   so that its peak memory (self + pool workers, `ru_maxrss`) is its own; and
   with workers 1 on growing prefixes of the folder, to show linearity.
3. Reads a few files from their text (no cache), and scores a few with rtamt
   (the reference implementation, pure Python), extrapolated to all sessions.

Target: >= 1,000,000 steps per second per core end to end; peak memory under
500 MB whatever the number of sessions.
"""

from __future__ import annotations

import argparse
import json
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from peg_studio.session import SessionWriter, iter_session_paths, read_session
from peg_studio.tasks import load_task

SIGNALS = ("d_obs", "d_goal", "x", "y", "v", "theta", "t")
RTAMT_SPECS = {
    "avoid_obstacles": "always(d_obs >= 3)",
    "stay_in_workspace": "always((x >= 0) and (x <= 30) and (y >= 0) and (y <= 25))",
    "reach_goal": "eventually(d_goal < 1)",
}


def write_session(folder: str, index: int, steps: int) -> None:
    """One car-like session: a noisy drive from (3, 3) towards (27, 22), seeded by its index."""
    rng = np.random.default_rng(index)
    progress = np.linspace(0.0, 1.0, steps + 1)
    x = 3 + 24 * progress + np.cumsum(rng.normal(0, 0.02, steps + 1))
    y = 3 + 19 * progress + np.cumsum(rng.normal(0, 0.02, steps + 1))
    columns = {
        "d_obs": np.abs(4 + np.cumsum(rng.normal(0, 0.05, steps + 1))),
        "d_goal": np.hypot(27 - x, 22 - y),
        "x": x,
        "y": y,
        "v": np.abs(np.cumsum(rng.normal(0, 0.05, steps + 1))),
        "theta": np.cumsum(rng.normal(0, 0.01, steps + 1)),
        "t": 0.1 * np.arange(steps + 1),
    }
    rows = [
        dict(zip(SIGNALS, values, strict=True))
        for values in zip(*(columns[n].tolist() for n in SIGNALS), strict=True)
    ]
    observations = rng.normal(size=(steps + 1, 9)).tolist()
    actions = rng.uniform(-1, 1, size=(steps, 3)).tolist()
    task = load_task("car-2d")
    writer = SessionWriter.create(
        folder,
        task_name=task.name,
        task_file_hash=task.file_hash,
        env_id=task.env_id,
        env_config=task.env_config,
        seed=index,
        map=None,
        params={"width": 30.0, "height": 25.0},
        operator=f"synthetic:random-walk-{index}",
        input_device="bench",
        action_space={"dtype": "float64", "shape": [3]},
        observation_space={"dtype": "float64", "shape": [9]},
        dt=0.1,
        observation=observations[0],
        signals=rows[0],
    )
    for step in range(1, steps + 1):
        action = actions[step - 1]
        writer.write_step(
            sim_time=rows[step]["t"],
            action=action,
            raw={"steering": action[1], "throttle": max(action[0], 0.0)},
            reward=0.0,
            observation=observations[step],
            signals=rows[step],
        )
    writer.close("stopped")


def generate(folder: Path, sessions: int, steps: int, workers: int) -> float:
    started = time.perf_counter()
    with ProcessPoolExecutor(max_workers=workers) as pool:
        list(
            pool.map(
                write_session,
                [str(folder)] * sessions,
                range(sessions),
                [steps] * sessions,
                chunksize=8,
            )
        )
    return time.perf_counter() - started


def score_in_fresh_process(files_list: Path, workers: int, repeats: int) -> dict:
    """Run `score_paths` in new interpreters; the fastest of `repeats` runs (the machine is
    shared), with the largest peak memory seen, as a dict."""
    command = [sys.executable, __file__, "_score", str(files_list), "--workers", str(workers)]
    runs = [
        json.loads(subprocess.run(command, check=True, capture_output=True, text=True).stdout)
        for _ in range(repeats)
    ]
    best = min(runs, key=lambda run: run["seconds"])
    best["median_seconds"] = float(np.median([run["seconds"] for run in runs]))
    best["self_mb"] = max(run["self_mb"] for run in runs)
    best["worker_mb"] = max(run["worker_mb"] for run in runs)
    return best


def _score_child(files_list: Path, workers: int) -> None:
    from peg_studio.learn.scoring import score_paths

    files = files_list.read_text().split("\n")
    started = time.perf_counter()
    result = score_paths(files, workers=workers)
    seconds = time.perf_counter() - started
    assert not result.errors, result.errors[:3]
    self_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    children_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    steps = sum(line.steps for line in result.sessions)
    print(
        json.dumps(
            {
                "seconds": seconds,
                "sessions": len(result.sessions),
                "steps": steps,
                "self_mb": self_kb / 1024,
                "worker_mb": children_kb / 1024,
            }
        )
    )


def rtamt_seconds_per_session(paths: list[Path]) -> tuple[float, float]:
    """rtamt's time per session for the three specs, and its largest difference from ours."""
    import rtamt

    from peg_studio.learn.scoring import robustness_matrix

    task = load_task("car-2d")
    ours = robustness_matrix([read_session(path) for path in paths], task)
    difference = 0.0
    started = time.perf_counter()
    for row, path in enumerate(paths):
        session = read_session(path)
        data = {"time": list(range(len(session.sim_time)))}
        data.update(
            {name: session.signals[name].tolist() for name in ("d_obs", "d_goal", "x", "y")}
        )
        for column, spec in enumerate(task.specs):
            monitor = rtamt.StlDiscreteTimeSpecification()
            for name in ("d_obs", "d_goal", "x", "y"):
                monitor.declare_var(name, "float")
            monitor.spec = RTAMT_SPECS[spec.name]
            monitor.parse()
            value = monitor.evaluate({key: list(values) for key, values in data.items()})[0][1]
            difference = max(difference, abs(value - ours[row, column]))
    return (time.perf_counter() - started) / len(paths), difference


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sessions", type=int, default=1000)
    parser.add_argument("--steps", type=int, default=3600)
    parser.add_argument("--rtamt-sessions", type=int, default=3)
    parser.add_argument("--generate-workers", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3, help="runs per measurement (best)")
    parser.add_argument("--keep", type=Path, help="write (or reuse) the sessions in this folder")
    args = parser.parse_args()
    folder = args.keep or Path(tempfile.mkdtemp(prefix="peg-bench-"))
    folder.mkdir(parents=True, exist_ok=True)
    try:
        existing = sorted(iter_session_paths([folder]))
        if len(existing) < args.sessions:
            seconds = generate(
                folder, args.sessions - len(existing), args.steps, args.generate_workers
            )
            count = args.sessions - len(existing)
            print(f"wrote {count} sessions of {args.steps} steps in {seconds:.1f} s")
        files = sorted(iter_session_paths([folder]))[: args.sessions]
        text_mb = sum(path.stat().st_size for path in files) / 2**20
        cache_mb = sum(path.with_suffix(".pegc").stat().st_size for path in files) / 2**20
        print(f"{len(files)} files: {text_mb:.0f} MB of text, {cache_mb:.0f} MB of columnar cache")

        for workers in (1, 2):
            listing = folder / f"files-{workers}.txt"
            listing.write_text("\n".join(map(str, files)))
            run = score_in_fresh_process(listing, workers, args.repeats)
            rate = run["steps"] / run["seconds"]
            print(
                f"score --workers {workers}: {run['sessions']} sessions, {run['steps']:,} steps "
                f"in {run['seconds']:.2f} s (median of {args.repeats}: "
                f"{run['median_seconds']:.2f} s) = {rate:,.0f} steps/s = {rate / workers:,.0f} "
                f"steps/s/core; peak memory {run['self_mb']:.0f} MB main + "
                f"{run['worker_mb']:.0f} MB largest worker"
            )
        print("linearity (workers 1, best of repeats):")
        counts = sorted({max(1, len(files) // 8), len(files) // 4, len(files) // 2, len(files)})
        seconds = []
        for count in counts:
            listing = folder / "files-prefix.txt"
            listing.write_text("\n".join(map(str, files[:count])))
            run = score_in_fresh_process(listing, 1, args.repeats)
            seconds.append(run["seconds"])
            print(f"  {count:5d} sessions: {run['seconds']:.3f} s, peak {run['self_mb']:.0f} MB")
        slope, intercept = np.polyfit(counts, seconds, 1)
        fitted = np.polyval([slope, intercept], counts)
        r2 = 1 - np.sum((seconds - fitted) ** 2) / np.sum((seconds - np.mean(seconds)) ** 2)
        print(
            f"  fit t = {intercept:.3f} s + {1e3 * slope:.3f} ms x sessions (R^2 {r2:.4f}): "
            f"{args.steps / slope:,.0f} steps/s once started"
        )

        sample = files[: max(1, args.rtamt_sessions)]
        started = time.perf_counter()
        for path in sample:
            read_session(path, use_cache=False)
        text_ms = 1e3 * (time.perf_counter() - started) / len(sample)
        timings = []
        for path in sample:
            begin = time.perf_counter()
            read_session(path)
            timings.append(time.perf_counter() - begin)
        cache_ms = 1e3 * min(timings)
        print(f"read one session: {text_ms:.1f} ms from its text, {cache_ms:.2f} ms from its cache")
        per_session, difference = rtamt_seconds_per_session(sample)
        total = per_session * len(files)
        steps = args.steps * len(files)
        print(
            f"rtamt (measured on {len(sample)} sessions, extrapolated to {len(files)}): "
            f"{per_session:.2f} s per session, ~{total:,.0f} s in all = "
            f"{steps / total:,.0f} steps/s; largest |rho difference| from ours {difference:.1e}"
        )
    finally:
        if args.keep is None:
            shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "_score":
        _score_child(Path(sys.argv[2]), int(sys.argv[4]))
    else:
        main()
