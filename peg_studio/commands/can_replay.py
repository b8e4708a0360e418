"""`peg-studio can-replay`: a recorded .asc/.blf/.log file sent onto a bus with its timing.

The default bus is python-can's `udp_multicast` on the group the bundled CAN
input files listen to, so `can-replay` in one terminal drives `record` or
`can-monitor` in another on the same machine. Timestamps that go backwards or
jump are re-based with a warning (`peg_studio.input.can_log`).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from peg_studio.commands import real_number, whole_number

HELP = "replay a recorded CAN log (.asc, .blf, .log, ...) onto a bus with its original timing"
DEFAULT_INTERFACE = "udp_multicast"
DEFAULT_CHANNEL = "239.74.163.2"
"""python-can's IPv4 multicast group, which the bundled CAN input files use too."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from peg_studio.input.can_log import DEFAULT_SKIP_S

    parser.add_argument(
        "log", metavar="LOG", help="a log file python-can reads (.asc, .blf, .log, .trc, ...)"
    )
    parser.add_argument(
        "--map",
        metavar="FILE",
        help="a CAN input file: send on the bus its [bus] section names (every option)",
    )
    parser.add_argument(
        "--interface",
        help=f"python-can interface (default: the --map file's, else {DEFAULT_INTERFACE}, "
        "which reaches other programs on this machine; virtual reaches only this process)",
    )
    parser.add_argument(
        "--channel",
        help=f"bus channel to send on (default for udp_multicast: {DEFAULT_CHANNEL})",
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
        default=DEFAULT_SKIP_S,
        help="longest pause kept from the log, in seconds (a longer gap is a jump in the log's "
        f"clock: shortened, with a warning; default {DEFAULT_SKIP_S:g})",
    )


def run(args: argparse.Namespace) -> int:
    from peg_studio.errors import ConfigError
    from peg_studio.input.can_log import Pacing, Sender, open_log, paced
    from peg_studio.input.can_source import (
        BUS_FLAGS_FIX,
        PROCESS_LOCAL_INTERFACES,
        BusOptions,
        load_can_config,
        open_bus,
    )

    if args.map:
        bus_options = (
            load_can_config(args.map).with_bus(args.interface, args.channel, args.bitrate).bus
        )
    else:
        interface = args.interface or DEFAULT_INTERFACE
        channel = args.channel or (DEFAULT_CHANNEL if interface == DEFAULT_INTERFACE else None)
        if channel is None:
            raise ConfigError(f"give --channel for the {interface!r} interface")
        bus_options = BusOptions(interface=interface, channel=channel, bitrate=args.bitrate)
    path = Path(args.log)
    reader = open_log(path)
    if bus_options.interface in PROCESS_LOCAL_INTERFACES:
        print(
            f"note: python-can's {bus_options.interface!r} interface reaches only buses in this "
            "process: another program receives nothing (use --interface udp_multicast)",
            file=sys.stderr,
        )
    try:
        bus = open_bus(bus_options, fix=BUS_FLAGS_FIX)
    except BaseException:
        reader.stop()
        raise
    pacing = Pacing(path.name, lambda line: print(f"warning: {line}", file=sys.stderr))
    started = time.monotonic()
    sender = Sender(bus)
    try:
        sender.send_all(paced(reader, pacing, skip_s=args.skip, timing=not args.ignore_timing))
    except (ValueError, OSError) as error:
        raise ConfigError(f"{path}: unreadable after {sender.sent} frames: {error}") from None
    finally:
        reader.stop()
        bus.shutdown()
    elapsed = time.monotonic() - started
    if pacing.summary():
        print(f"warning: {pacing.summary()}", file=sys.stderr)
    where = bus_options.describe()
    print(f"replayed {sender.sent} frames from {path.name} onto {where} in {elapsed:.2f} s")
    return 0
