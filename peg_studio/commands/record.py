"""`peg-studio record`: a headless recording from a synthetic demonstrator, a script or a CAN log.

The session is written by the same `SessionRecorder` the studio uses. Input
buttons act as in the studio: "pause" toggles pausing (frames are not stepped
while paused), "discard" ends the take marked discarded. The recording ends
when the episode ends, the input finishes, or `--max-steps` is reached; the
outcome is derived from the env's termination and the task's hard specs.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from peg_studio.commands import whole_number

HELP = "record a session headless from bot:NAME, script:FILE or can:FILE input"
HEADLESS_INPUTS = ("bot", "script", "can")
MAX_IDLE_FRAMES = 100_000
"""Frames without an action in a row before the input is taken to be stuck."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", metavar="T", required=True, help="task name or .toml file")
    parser.add_argument(
        "--input",
        metavar="SOURCE",
        required=True,
        help="bot:NAME (a synthetic demonstrator), script:FILE or can:FILE",
    )
    parser.add_argument(
        "--seed", type=whole_number(0), default=0, help="env and demonstrator seed (0)"
    )
    parser.add_argument("--out", metavar="DIR", type=Path, required=True, help="session folder")
    parser.add_argument(
        "--operator",
        metavar="NAME",
        help="who demonstrated (default: synthetic:NAME for bots, else 'scripted')",
    )
    parser.add_argument(
        "--realtime", action="store_true", help="pace steps at the env's own rate, as a person"
    )
    parser.add_argument(
        "--max-steps",
        type=whole_number(0),
        metavar="N",
        help="stop after N steps (default: the env's limit)",
    )


def run(args: argparse.Namespace) -> int:
    from peg_studio.errors import ConfigError
    from peg_studio.input import open_source
    from peg_studio.input.sources import tick_seconds
    from peg_studio.session import SessionRecorder
    from peg_studio.tasks import load_task

    kind = args.input.partition(":")[0]
    if kind not in HEADLESS_INPUTS:
        raise ConfigError(
            f"record is headless and cannot read {args.input!r}; use bot:NAME, script:FILE or "
            "can:FILE (interactive devices record in the studio)"
        )
    task = load_task(args.task)
    env = task.make_env()
    source = open_source(args.input, task=task, env=env, seed=args.seed)
    try:
        operator = args.operator or (source.name if kind == "bot" else "scripted")
        recorder = SessionRecorder.create(
            args.out,
            task=task,
            env=env,
            seed=args.seed,
            operator=operator,
            input_device=source.name,
        )
        seconds = tick_seconds(env) or 1.0 / env.metadata.get("render_fps", 4)
        outcome = _drive(recorder, source, args.max_steps, seconds if args.realtime else None)
        recorder.close(outcome)
    finally:
        source.close()
        env.close()
    print(recorder.path)
    return 0


def _drive(recorder, source, max_steps: int | None, seconds_per_step: float | None) -> str | None:
    """Step the recorder from the source until the take ends; the outcome when it is not derived."""
    source.reset(recorder.last_observation, recorder.last_info)
    started = time.monotonic()
    idle = 0
    try:
        while not recorder.episode_over and (max_steps is None or recorder.steps < max_steps):
            frame = source.next_frame(recorder.last_observation, recorder.last_info)
            if frame is None:
                break
            if "discard" in frame.buttons:
                return "discarded"
            if "pause" in frame.buttons:
                (recorder.resume if recorder.paused else recorder.pause)()
            if recorder.paused or frame.action is None:
                idle += 1
                if idle > MAX_IDLE_FRAMES:
                    break
                continue
            idle = 0
            recorder.step(frame.action, raw=frame.raw)
            if seconds_per_step is not None:
                time.sleep(max(0.0, started + recorder.steps * seconds_per_step - time.monotonic()))
    except KeyboardInterrupt:
        recorder.close("stopped")
        raise
    return None
