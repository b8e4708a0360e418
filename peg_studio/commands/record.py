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
from pathlib import Path

from peg_studio.commands import whole_number

HELP = "record a session headless from bot:NAME, script:FILE or can:FILE input"
HEADLESS_INPUTS = ("bot", "script", "can")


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
        recording.drive(
            args.max_steps,
            seconds if args.realtime else None,
            require_input=args.require_input,
            warn=lambda message: print(f"warning: {message}", file=sys.stderr),
        )
    finally:
        recording.close()  # saves a take still recording (max steps, Ctrl+C)
        player = getattr(source, "player", None)
        for line in player.warnings if player is not None else ():
            print(f"warning: {line}", file=sys.stderr)
    print(take.path)
    return 0
