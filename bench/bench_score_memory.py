"""Peak memory of scoring one long session: from its text (no cache) and from its cache.

    .venv/bin/python bench/bench_score_memory.py [--steps 1000000] [--baseline DIR]

Writes a grid-15x15 session of `--steps` steps (a real recording's records, repeated with
their step numbers and values changed) into a temporary folder, then scores it with
`score_paths`, each measurement in a fresh interpreter: cold (the text is parsed and
validated, and its cache written) and warm (the cache read). Each child reports its peak
resident memory (``ru_maxrss``) beyond what it held after importing the scorer, wall and
CPU time. The columnar data (the cache file's size) is the yardstick: the target is a
peak of at most about twice that. With ``--baseline DIR`` (another checkout's root, e.g.
``git worktree add /tmp/main_ref main``), the same file is also scored by that code,
right before, for a before/after in one run.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import json
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TASK = "grid-15x15"
ROOT = Path(__file__).resolve().parent.parent


def write_long_session(folder: Path, steps: int) -> Path:
    """A valid session of `steps` steps: a recorded header and reset, then step records made
    from a recorded step with i, times and signals changing (so nothing repeats exactly)."""
    from peg_studio.experiments.demonstrations import record_synthetic
    from peg_studio.tasks import load_task

    task = load_task(TASK)
    (short,) = record_synthetic(task, task.make_env(), ["careful"], seed=0, out_dir=folder)
    header, reset, step = short.path.read_bytes().split(b"\n")[:3]
    record = json.loads(step)
    short.path.unlink()
    short.path.with_suffix(".pegc").unlink(missing_ok=True)
    header_record = json.loads(header)
    path = folder / "long.pegs"
    with open(path, "wb") as out:
        out.write(header + b"\n" + reset + b"\n")
        for index in range(1, steps + 1):
            record["i"] = index
            record["sim_time"] = float(index)
            record["host_time"] = 1000.0 + index * 0.25
            record["signals"]["t"] = float(index)
            record["signals"]["d_goal"] = float(index % 29)
            out.write(json.dumps(record, separators=(",", ":")).encode() + b"\n")
        footer = {
            "type": "footer",
            "outcome": "stopped",
            "steps": steps,
            "duration_s": steps * 0.25,
            "end_time": header_record["start_time"],
            "episode_over": True,
        }
        out.write(json.dumps(footer, separators=(",", ":")).encode() + b"\n")
    return path


def _score_child(path: str) -> None:
    """One measurement in a fresh interpreter; prints JSON."""
    from peg_studio.learn.scoring import score_paths

    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    started, cpu = time.perf_counter(), time.process_time()
    result = score_paths([path], include_incomplete=True)
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu
    if result.errors:
        raise SystemExit(f"scoring failed: {result.errors[0].error}")
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(json.dumps({"import_kb": before, "peak_kb": peak, "wall_s": wall, "cpu_s": cpu}))


def measure(code_root: Path, path: Path, *, cold: bool) -> dict:
    if cold:
        path.with_suffix(".pegc").unlink(missing_ok=True)
    environment = {**os.environ, "PYTHONPATH": str(code_root)}
    completed = subprocess.run(
        [sys.executable, __file__, "_score", str(path)],
        check=True,
        capture_output=True,
        text=True,
        env=environment,
        cwd=code_root,
    )
    return json.loads(completed.stdout)


def report(label: str, run: dict, columns_mb: float) -> None:
    extra_mb = (run["peak_kb"] - run["import_kb"]) / 1024
    print(
        f"{label}: peak {run['peak_kb'] / 1024:,.0f} MB, {extra_mb:,.0f} MB beyond the imports "
        f"= {extra_mb / columns_mb:.2f}x the columnar data; {run['wall_s']:.1f} s "
        f"({run['cpu_s']:.1f} s CPU)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1_000_000)
    parser.add_argument("--baseline", type=Path, help="another checkout's root to compare with")
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="peg-bench-memory-"))
    try:
        started = time.perf_counter()
        path = write_long_session(folder, args.steps)
        text_mb = path.stat().st_size / 2**20
        print(
            f"wrote a {TASK} session of {args.steps:,} steps: {text_mb:,.0f} MB of text "
            f"in {time.perf_counter() - started:.0f} s"
        )
        trees = [("before", args.baseline)] if args.baseline else []
        trees.append(("now", ROOT))
        for name, root in trees:
            cold = measure(root, path, cold=True)
            columns_mb = path.with_suffix(".pegc").stat().st_size / 2**20
            print(f"{name}: the cache (the columnar data) is {columns_mb:,.0f} MB")
            report(f"{name}, cold (from the text)", cold, columns_mb)
            report(f"{name}, warm (from the cache)", measure(root, path, cold=False), columns_mb)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "_score":
        _score_child(sys.argv[2])
    else:
        main()
