"""Memory of a take: bytes kept per recorded step, by the library recorder and by the studio.

Run: SDL_VIDEODRIVER=dummy SDL_AUDIODRIVER=dummy .venv/bin/python bench/bench_record_memory.py
     [--checkpoints 1000,5000,20000] [--paths library,studio] [--tasks car-2d,grid-15x15]
     [--top 8] [--no-trace]

Each (path, task) pair records one take of max(checkpoints) steps; the task is
a copy of the bundled one whose episode cap allows that many steps (the grid's
slip is 0, so the walk below never falls into an obstacle):

- library: `SessionRecorder` (peg_studio.session) steps the env and writes the
  `.pegs` file, driven by a synthetic demonstrator through the demonstrators'
  own `to_action` / `raw`: the car circles (full left steering,
  some throttle), the grid clicker walks back and forth between two safe
  cells (the bundled demonstrators reach the goal within a few hundred steps,
  which would end the take).
- studio: the Record scene driven headless as bench/bench_ui.py does (its
  `record_app` and, for the car, its held keys: one control step per frame,
  so every frame steps, records, updates the spec monitors and draws); the
  grid is driven by the same walking clicker as a `bot` input source, one
  click per frame.

At each checkpoint (after a garbage collection) it reports the memory traced
by tracemalloc since the take started, per step overall and per step since
the previous checkpoint (the marginal cost, which must be flat), the process
RSS, and the allocation sites (file:line) that grew most since the start.
tracemalloc slows everything down and its own bookkeeping inflates RSS; with
`--no-trace` only RSS is measured (faster, and RSS then means what it says).
Each take runs in its own process, so its RSS is not another take's.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import subprocess
import sys
import tempfile
import time
import tracemalloc
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_ui import hold_circle_keys, long_task_file, record_app

from peg_studio.worlds import world_of
from peg_studio.worlds.car.env import CarControls

CIRCLE = CarControls(-1.0, 0.6, 0.0, 1)


class Circler:
    """A synthetic car demonstrator that circles in the open for as long as it is asked."""

    label = "synthetic:circle"

    def __init__(self, env: Any) -> None:
        self.driver = world_of(env).make_demonstrator("good", env, 0)  # its intent -> action
        self.to_action, self.raw = self.driver.to_action, self.driver.raw

    def reset(self, observation: Any, info: Mapping[str, Any]) -> None:
        pass

    def act(self, observation: Any, info: Mapping[str, Any]) -> CarControls:
        return CIRCLE


class Pacer:
    """A synthetic grid demonstrator that clicks back and forth between two safe cells."""

    label = "synthetic:pacer"

    def __init__(self, env: Any) -> None:
        self.env = env.unwrapped
        clicker = world_of(env).make_demonstrator("good", env, 0)  # its intent -> action
        self.to_action, self.raw = clicker.to_action, clicker.raw

    def reset(self, observation: Any, info: Mapping[str, Any]) -> None:
        env = self.env
        self.home = env.state_to_cell(env.state)
        row, col = self.home
        for d_row, d_col in ((0, 1), (1, 0), (0, -1), (-1, 0)):
            cell = (row + d_row, col + d_col)
            if (
                0 <= cell[0] < env.nrow
                and 0 <= cell[1] < env.ncol
                and not env.is_terminal(env.cell_to_state(*cell))
            ):
                self.away = cell
                return
        raise RuntimeError(f"no safe neighbour of the start cell {self.home}")

    def act(self, observation: Any, info: Mapping[str, Any]) -> tuple[int, int]:
        cell = self.env.state_to_cell(int(observation))
        return self.away if cell == self.home else self.home


def rss_bytes() -> int:
    with open("/proc/self/statm", encoding="ascii") as statm:
        return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def measure(
    step: Callable[[], None], steps_done: Callable[[], int], checkpoints: list[int], top: int
) -> list[dict]:
    """Call `step` until each checkpoint of `steps_done()`; the memory at each, from the start."""
    tracing = tracemalloc.is_tracing()
    gc.collect()
    start_steps = steps_done()
    start_rss = rss_bytes()
    start_snapshot = _snapshot() if tracing else None
    start_traced = tracemalloc.get_traced_memory()[0] if tracing else 0  # the snapshot included
    rows: list[dict] = []
    previous_steps, previous_traced = start_steps, start_traced
    started = time.perf_counter()
    for checkpoint in checkpoints:
        while steps_done() - start_steps < checkpoint:
            step()
        gc.collect()
        steps = steps_done() - start_steps
        row: dict[str, Any] = {
            "steps": steps,
            "seconds": round(time.perf_counter() - started, 1),
            "rss_mb": round(rss_bytes() / 2**20, 1),
            "rss_bytes_per_step": round((rss_bytes() - start_rss) / steps),
        }
        if tracing:
            traced = tracemalloc.get_traced_memory()[0]
            row["bytes_per_step"] = round((traced - start_traced) / steps)
            row["marginal_bytes_per_step"] = round(
                (traced - previous_traced) / max(steps - (previous_steps - start_steps), 1)
            )
            snapshot = _snapshot()
            row["top"] = [
                f"{_short(stat.traceback[0].filename)}:{stat.traceback[0].lineno} "
                f"{stat.size_diff / steps:+.0f} B/step ({stat.count_diff:+d} blocks)"
                for stat in snapshot.compare_to(start_snapshot, "lineno")[:top]
            ]
            del snapshot  # before the next reading: a snapshot's traces are traced too
            previous_traced = traced
        previous_steps = steps_done()
        rows.append(row)
    return rows


def _snapshot() -> tracemalloc.Snapshot:
    return tracemalloc.take_snapshot().filter_traces(
        [tracemalloc.Filter(False, tracemalloc.__file__)]
    )


def _short(filename: str) -> str:
    for marker in ("/peg_studio/", "/site-packages/", "/lib/python"):
        if marker in filename:
            return filename[filename.index(marker) + 1 :]
    return filename


def walker(task: Any, env: Any) -> Any:
    return Pacer(env) if world_of(task).turn_based else Circler(env)


def library_take(folder: Path, task_file: Path, checkpoints: list[int], top: int) -> list[dict]:
    from peg_studio.session import SessionRecorder
    from peg_studio.tasks import load_task

    task = load_task(task_file)
    env = task.make_env(seed=0)
    demonstrator = walker(task, env)
    recorder = SessionRecorder.create(
        folder / "library",
        task=task,
        env=env,
        seed=0,
        operator="bench",
        input_device=demonstrator.label,
    )
    demonstrator.reset(recorder.last_observation, recorder.last_info)

    def step() -> None:
        intent = demonstrator.act(recorder.last_observation, recorder.last_info)
        recorder.step(demonstrator.to_action(intent), raw=demonstrator.raw(intent))

    try:
        return measure(step, lambda: recorder.steps, checkpoints, top)
    finally:
        recorder.close("stopped")
        env.close()


def studio_take(folder: Path, task_file: Path, checkpoints: list[int], top: int) -> list[dict]:
    from peg_studio.input.bots import BotSource
    from peg_studio.session.take import TakeState

    app = record_app(folder / "studio", task_file)
    scene = app.stack.top
    recording = scene.recording
    if scene.controller.steers:
        hold_circle_keys()
    else:
        recording.source = BotSource(Pacer(scene.env), recording.source.controller)
        recording.source.reset(recording.observation, recording.info)
        scene.scene_buttons.add("record")
    while recording.take is None or recording.starting:  # the file is opened in a job thread
        if recording.status is not TakeState.READY:
            raise RuntimeError(f"the take did not start: {recording.status}")
        app.frame(scene.step_dt)

    def step() -> None:
        app.frame(scene.step_dt)
        if app.stack.top is not scene:  # a failure dialog: the log says why
            raise RuntimeError(f"the Record scene failed: {app.stack.top.name}")
        if recording.status is not TakeState.RECORDING:
            raise RuntimeError(f"the take ended early ({recording.status}, {recording.notice})")

    try:
        return measure(step, lambda: recording.steps, checkpoints, top)
    finally:
        app.close()


PATHS = {"library": library_take, "studio": studio_take}


def run_one(path: str, task_name: str, checkpoints: list[int], top: int) -> list[dict]:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        config = {"slip": "0.0"} if task_name.startswith("grid") else {}
        task_file = long_task_file(folder, task_name, checkpoints[-1], **config)
        return PATHS[path](folder, task_file, checkpoints, top)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoints", default="1000,5000,20000")
    parser.add_argument("--paths", default="library,studio")
    parser.add_argument("--tasks", default="car-2d,grid-15x15")
    parser.add_argument("--top", type=int, default=8, help="allocation sites shown per checkpoint")
    parser.add_argument("--no-trace", action="store_true", help="RSS only, without tracemalloc")
    parser.add_argument("--one", help=argparse.SUPPRESS)  # PATH:TASK, in this process
    args = parser.parse_args(argv)
    checkpoints = sorted(int(value) for value in args.checkpoints.split(","))
    if args.one:
        if not args.no_trace:
            tracemalloc.start()
        path, task_name = args.one.split(":")
        for row in run_one(path, task_name, checkpoints, args.top):
            print(json.dumps({"path": path, "task": task_name, **row}), flush=True)
        return 0
    summary = []
    for task_name in args.tasks.split(","):
        for path in args.paths.split(","):
            # one process per take, so that its RSS is its own
            command = [sys.executable, __file__, "--one", f"{path}:{task_name}"]
            command += ["--checkpoints", args.checkpoints, "--top", str(args.top)]
            command += ["--no-trace"] if args.no_trace else []
            child = subprocess.run(command, stdout=subprocess.PIPE, text=True, check=True)
            rows = [json.loads(line) for line in child.stdout.splitlines() if line.startswith("{")]
            for row in rows:
                print(json.dumps(row), flush=True)
            last = rows[-1]
            summary.append(
                f"{path:8s} {task_name:11s} {last['steps']:6d} steps: "
                + (
                    f"{last['bytes_per_step']} B/step traced "
                    f"(marginal {'/'.join(str(r['marginal_bytes_per_step']) for r in rows)}), "
                    if "bytes_per_step" in last
                    else ""
                )
                + f"RSS +{last['rss_bytes_per_step']} B/step, {last['rss_mb']} MB"
            )
    print("\n".join(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
