"""`peg-studio studio`: the desktop application (also what `peg-studio` alone opens)."""

from __future__ import annotations

import argparse
from pathlib import Path

from peg_studio.commands import whole_number
from peg_studio.paths import DEFAULT_SESSIONS_DIR

HELP = "open the studio: record, review, graph, train and replay in one window"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", default=None, help="task name or file (default: grid-8x8)")
    parser.add_argument(
        "--input",
        default="keyboard",
        help="input device: keyboard, wheel[:GUID], can:FILE, bot:NAME",
    )
    parser.add_argument(
        "--sessions", type=Path, default=DEFAULT_SESSIONS_DIR, help="folder of recorded sessions"
    )
    parser.add_argument(
        "--replay",
        metavar="LOG",
        type=Path,
        default=None,
        help="with --input can:FILE, Record plays this CAN log into the input (in this process)",
    )
    parser.add_argument("--operator", default="", help="operator name recorded in new sessions")
    parser.add_argument(
        "--seed", type=whole_number(0), default=0, help="first seed of new recordings"
    )
    parser.add_argument(
        "--size", type=window_size, default="1280x800", help="window size WIDTHxHEIGHT"
    )
    headless = parser.add_argument_group("headless (tests, screenshots)")
    headless.add_argument(
        "--headless", action="store_true", help="run under the dummy video driver"
    )
    headless.add_argument(
        "--frames", type=whole_number(1), default=None, help="stop after N frames"
    )
    headless.add_argument("--script", type=Path, default=None, help="JSON script of timed inputs")
    headless.add_argument(
        "--screenshot", type=Path, default=None, help="save the last frame as PNG"
    )


def window_size(text: str) -> tuple[int, int]:
    """An argparse type: WIDTHxHEIGHT, at least the smallest window the scenes are laid out for."""
    from peg_studio.ui.app import MIN_WINDOW  # only the studio command parses --size

    smallest = f"{MIN_WINDOW[0]}x{MIN_WINDOW[1]}"
    try:
        width, height = (int(part) for part in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected WIDTHxHEIGHT such as 1280x800, got {text!r}"
        ) from None
    if width < MIN_WINDOW[0] or height < MIN_WINDOW[1]:
        raise argparse.ArgumentTypeError(f"expected a window of at least {smallest}, got {text!r}")
    return width, height


def run(args: argparse.Namespace) -> int:
    from peg_studio.ui.studio import run_studio

    return run_studio(args)
