"""`peg-studio record`: a headless recording from a synthetic demonstrator, a script or a CAN bus.

The take is recorded by the same `peg_studio.recording.Recording` the studio's
Record scene runs, so input buttons act as in the studio: "pause" toggles
pausing (frames are not stepped while paused), "confirm" stops and saves,
"discard" ends the take marked discarded. The recording ends when the episode
ends, the input finishes, or `--max-steps` is reached; the outcome is derived
from the env's termination and the task's hard specs. `--replay LOG` plays a
CAN log into the CAN input in this process. An input that gives nothing usable
within a few seconds (a dead bus, the wrong input file) is warned about on
stderr once, or ends the run as an error with `--require-input`.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from peg_studio.commands import whole_number

if TYPE_CHECKING:
    from peg_studio.recording import Recording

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
        "--replay",
        metavar="LOG",
        type=Path,
        help="with can:FILE, play this CAN log (.asc, .blf, .log, ...) into the input, in this "
        "process, with its timing; the take ends with the log",
    )
    parser.add_argument(
        "--require-input",
        action="store_true",
        help="fail when the input gives no usable value within a few seconds (instead of a "
        "warning and a neutral take)",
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
    from peg_studio.recording import Recording
    from peg_studio.tasks import load_task

    kind = args.input.partition(":")[0]
    if kind not in HEADLESS_INPUTS:
        raise ConfigError(
            f"record is headless and cannot read {args.input!r}; use bot:NAME, script:FILE or "
            "can:FILE (interactive devices record in the studio)"
        )
    task = load_task(args.task)
    env = task.make_env()
    source = open_source(args.input, task=task, env=env, seed=args.seed, replay=args.replay)
    operator = args.operator or (source.name if kind == "bot" else "scripted")
    recording = Recording(task, env, source, args.out, seed=args.seed, operator=operator)
    try:
        take = recording.start()
        seconds = recording.step_seconds or 1.0 / env.metadata.get("render_fps", 4)
        _drive(recording, args.max_steps, seconds if args.realtime else None, args.require_input)
    finally:
        recording.close()  # saves a take still recording (max steps, Ctrl+C)
        player = getattr(source, "player", None)
        for line in player.warnings if player is not None else ():
            print(f"warning: {line}", file=sys.stderr)
    print(take.path)
    return 0


def _drive(
    recording: Recording,
    max_steps: int | None,
    seconds_per_step: float | None,
    require_input: bool = False,
) -> None:
    """Tick the recording until its take ends, `max_steps` are recorded or the input is stuck.

    A dead input is said once on stderr; with `require_input` it is a DeviceError."""
    from peg_studio.errors import DeviceError

    started = time.monotonic()
    idle = 0
    warned = False
    while recording.active and (max_steps is None or recording.steps < max_steps):
        steps = recording.steps
        recording.tick()
        dead = recording.source.dead_input
        if dead and require_input:
            if recording.active:
                recording.discard()
            raise DeviceError(f"{dead} (--require-input: the take is kept, marked discarded)")
        if dead and not warned:
            warned = True
            print(f"warning: {dead}; the take records neutral controls", file=sys.stderr)
        if recording.steps == steps:
            idle += 1
            if idle > MAX_IDLE_FRAMES:
                return
            continue
        idle = 0
        if seconds_per_step is not None:
            time.sleep(max(0.0, started + recording.steps * seconds_per_step - time.monotonic()))
