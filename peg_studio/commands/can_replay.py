"""`peg-studio can-replay`: a recorded .asc/.blf/.log file sent onto a bus with its timing."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from peg_studio.commands import real_number, whole_number

HELP = "replay a recorded CAN log (.asc, .blf, .log, ...) onto a bus with its original timing"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "log", metavar="LOG", help="a log file python-can reads (.asc, .blf, .log, .trc, ...)"
    )
    parser.add_argument("--channel", required=True, help="bus channel to send on")
    parser.add_argument(
        "--interface", default="virtual", help="python-can interface (default: virtual)"
    )
    parser.add_argument(
        "--bitrate", type=whole_number(1), help="bit rate in bit/s (where the interface needs it)"
    )
    parser.add_argument(
        "--ignore-timing", action="store_true", help="send as fast as the bus takes frames"
    )
    parser.add_argument(
        "--skip",
        type=real_number(0, low_open=True),
        default=60.0,
        help="longest pause kept from the log, in seconds (longer gaps are shortened; default 60)",
    )


def run(args: argparse.Namespace) -> int:
    import can

    from peg_studio.errors import ConfigError, DeviceError
    from peg_studio.input.can_source import BUS_FLAGS_FIX, open_bus

    path = Path(args.log)
    if not path.is_file():
        raise ConfigError(f"{path}: log file not found")
    try:
        reader = can.LogReader(str(path))
    except ValueError as error:
        raise ConfigError(f"{path}: not a CAN log python-can can read: {error}") from None
    bus = open_bus(args.interface, args.channel, args.bitrate, fix=BUS_FLAGS_FIX)
    sent = 0
    started = time.monotonic()
    try:
        for message in can.MessageSync(reader, timestamps=not args.ignore_timing, skip=args.skip):
            if message.is_error_frame:
                continue
            message.channel = None
            try:
                bus.send(message)
            except can.CanError as error:
                raise DeviceError(f"sending frame {sent + 1} failed: {error}") from None
            sent += 1
    except (ValueError, OSError) as error:
        raise ConfigError(f"{path}: unreadable after {sent} frames: {error}") from None
    finally:
        reader.stop()
        bus.shutdown()
    elapsed = time.monotonic() - started
    where = f"{args.interface} {args.channel}"
    print(f"replayed {sent} frames from {path.name} onto {where} in {elapsed:.2f} s")
    return 0
