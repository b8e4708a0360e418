"""Studio frame times: the Record scene with the live spec panel, and the UI while training runs.

Run: .venv/bin/python bench/bench_ui.py [--car-minutes 10] [--grid-takes 20]

1. Record, car: a car task whose episode cap is raised to `--car-minutes` of
   simulated driving; the keyboard holds full left steering and the throttle,
   so the car circles for the whole recording. Every frame advances exactly one
   control step (so each measured frame steps the env, records the step,
   updates every spec's prefix monitor and draws the world, HUD and panel).
   Frame times are reported overall and for the first and the last minute of
   the recording: they must not grow with its length.
2. Record, grid (grid-15x15): the synthetic demonstrator clicks one move per
   frame; finished takes are saved and new ones started (`--grid-takes`). The
   loop is paced at 60 frames per second, as the studio's is; frames that
   stepped the env are also reported on their own.
3. Train: grid-15x15 Double-Q, then car-2d PPO (the Train scene's quick
   budget, 10k steps: reward fit, PPO and test rollouts, 15-25 s here), in the
   worker process while the window draws the Train scene at full speed (no
   frame cap): frames per second during each training.

Targets: Record p99 <= 8 ms for both worlds (headless, dummy video driver);
the UI stays above 30 fps while training runs.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")

import numpy as np
import pygame

from peg_studio.paths import TASKS_DIR
from peg_studio.session.take import TakeState
from peg_studio.ui.app import App, StudioContext
from peg_studio.ui.record import RecordScene

P99_TARGET_MS = 8.0
FPS_TARGET = 30.0


def _percentiles(times_s: list[tuple[float, float]]) -> dict[str, float]:
    """Wall-clock and CPU (this thread) frame times: the machine is shared, so both count."""
    wall = np.asarray([t[0] for t in times_s]) * 1e3
    cpu = np.asarray([t[1] for t in times_s]) * 1e3
    return {
        "frames": len(wall),
        "p50_ms": round(float(np.percentile(wall, 50)), 3),
        "p99_ms": round(float(np.percentile(wall, 99)), 3),
        "max_ms": round(float(wall.max()), 3),
        "cpu_p50_ms": round(float(np.percentile(cpu, 50)), 3),
        "cpu_p99_ms": round(float(np.percentile(cpu, 99)), 3),
    }


def _timed_frame(app: App, elapsed: float) -> tuple[float, float]:
    wall, cpu = time.perf_counter(), time.thread_time()
    app.frame(elapsed)
    return time.perf_counter() - wall, time.thread_time() - cpu


def _key(kind: int, name: str) -> None:
    pygame.event.post(
        pygame.event.Event(kind, key=pygame.key.key_code(name), mod=0, unicode="", scancode=0)
    )


def long_task_file(folder: Path, task_name: str, steps: int, **config: str) -> Path:
    """A copy of a bundled task whose episode cap allows `steps` steps (and `config` overrides)."""
    source = (TASKS_DIR / f"{task_name}.toml").read_text(encoding="utf-8")
    lines = []
    for line in source.splitlines():
        key = line.split("=")[0].strip()
        if key == "max_steps":
            line = f"max_steps = {steps + 100}"
        elif key in config:
            line = f"{key} = {config[key]}"
        lines.append(line)
    task_file = folder / f"{task_name}-long.toml"
    task_file.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return task_file


def record_app(folder: Path, task: str | Path, input_spec: str = "keyboard") -> App:
    """The studio, headless, on its Record scene for `task`."""
    context = StudioContext(
        task_name=str(task),
        sessions_dir=folder / "sessions",
        operator="bench",
        input_spec=input_spec,
    )
    return App(context, RecordScene(), headless=True)


def hold_circle_keys() -> None:
    """Full left steering and the throttle, held: the car circles in the open."""
    for name in ("left", "up"):
        _key(pygame.KEYDOWN, name)


def bench_car(folder: Path, minutes: float) -> dict:
    steps = int(minutes * 60 * 10)
    app = record_app(folder, long_task_file(folder, "car-2d", steps))
    scene = app.stack.top
    recording = scene.recording
    step_s = scene.step_dt
    hold_circle_keys()
    times: list[tuple[float, float]] = []
    while recording.status in (TakeState.READY, TakeState.RECORDING) and recording.steps < steps:
        times.append(_timed_frame(app, step_s))
    recorded = recording.steps
    state = recording.status.value
    app.close()
    minute = 600
    warm = times[30:]
    return {
        "world": "car-2d",
        "recorded_steps": recorded,
        "simulated_minutes": round(recorded / 600, 2),
        "ended": state,
        "all": _percentiles(warm),
        "first_minute": _percentiles(warm[:minute]),
        "last_minute": _percentiles(warm[-minute:]),
    }


def bench_grid(folder: Path, takes: int) -> dict:
    """Paced at 60 frames per second like the real loop, so the recorder's threads get time."""
    app = record_app(folder, "grid-15x15", "bot:good")
    scene = app.stack.top
    recording = scene.recording
    times: list[tuple[float, float]] = []
    stepping: list[tuple[float, float]] = []
    done = steps = 0
    while done < takes:
        before = recording.steps if recording.active else 0
        started = time.perf_counter()
        times.append(_timed_frame(app, 1 / 60))
        if recording.active and recording.steps > before:
            stepping.append(times[-1])
        if recording.status is TakeState.SAVED:
            done += 1
            steps += recording.steps
            scene.scene_buttons.add("record")
        time.sleep(max(0.0, 1 / 60 - (time.perf_counter() - started)))
    app.close()
    return {
        "world": "grid-15x15",
        "takes": done,
        "recorded_steps": steps,
        "all": _percentiles(times[30:]),
        "frames_with_a_step": _percentiles(stepping),
    }


TRAININGS = {
    "grid-15x15": "grid-15x15 Double-Q in a worker process",
    "car-2d": "car-2d PPO (quick budget) in a worker process",
}


def bench_training_fps(folder: Path, task_name: str) -> dict:
    """The Train scene's own start: its default reward source and budget, its worker process."""
    from peg_studio.ui.train import TrainScene

    context = StudioContext(task_name=task_name, sessions_dir=folder / "sessions", operator="bench")
    app = App(context, TrainScene(), headless=True)
    scene = app.stack.top
    while scene.catalog is None or scene.preview_job is not None:
        app.frame(1 / 60)
    scene.start()
    frames, started = 0, time.perf_counter()
    last = started
    frame_times = []
    while scene.train_job is not None:
        now = time.perf_counter()
        frame_times.append(_timed_frame(app, now - last))
        last = now
        frames += 1
    seconds = time.perf_counter() - started
    result = scene.result
    app.close()
    return {
        "training": TRAININGS[task_name],
        "seconds": round(seconds, 2),
        "frames": frames,
        "fps": round(frames / seconds, 1),
        "frame": _percentiles(frame_times),
        "finished": result is not None,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--car-minutes", type=float, default=10.0)
    parser.add_argument("--grid-takes", type=int, default=20)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        results = [
            bench_car(folder, args.car_minutes),
            bench_grid(folder, args.grid_takes),
            *(bench_training_fps(folder, task_name) for task_name in TRAININGS),
        ]
    for result in results:
        print(json.dumps(result))
    ok = all(r["all"]["p99_ms"] <= P99_TARGET_MS for r in results[:2]) and all(
        r["fps"] > FPS_TARGET for r in results[2:]
    )
    car, grid, *trainings = results
    print(
        f"record p99 wall (cpu): car {car['all']['p99_ms']} ({car['all']['cpu_p99_ms']}) ms, "
        f"first minute {car['first_minute']['p99_ms']}, "
        f"last minute {car['last_minute']['p99_ms']}; "
        f"grid {grid['all']['p99_ms']} ({grid['all']['cpu_p99_ms']}) ms; target <= {P99_TARGET_MS}"
    )
    verdict = "PASS" if ok else "FAIL"
    while_training = ", ".join(f"{r['training']}: {r['fps']} fps" for r in trainings)
    print(f"UI while training: {while_training} (target > {FPS_TARGET}); {verdict}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
