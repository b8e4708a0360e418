"""`peg-studio can-monitor`: controls, DBC signals or raw frames decoded live from a bus."""

from __future__ import annotations

import argparse
import sys
import threading
import time
from pathlib import Path
from typing import Any

from peg_studio.commands import real_number, whole_number

HELP = "show steering, throttle, brake and gear decoded live from a CAN bus"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--interface", help="python-can interface (socketcan, pcan, virtual, ...)")
    parser.add_argument("--channel", help="bus channel (can0, PCAN_USBBUS1, a virtual name, ...)")
    parser.add_argument(
        "--bitrate", type=whole_number(1), help="bit rate in bit/s (where the interface needs it)"
    )
    mapping = parser.add_mutually_exclusive_group()
    mapping.add_argument(
        "--map",
        metavar="FILE",
        help='a CAN input file (kind = "can": DBC or byte map); prints the controls',
    )
    mapping.add_argument("--dbc", metavar="FILE", help="a DBC file; prints every decoded signal")
    parser.add_argument(
        "--duration",
        type=real_number(0),
        default=0.0,
        help="stop after this many seconds (0: until Ctrl-C)",
    )
    parser.add_argument(
        "--interval",
        type=real_number(0, low_open=True),
        default=0.2,
        help="seconds between updates (default 0.2)",
    )


class _DbcMonitor:
    """Every message of a DBC decoded as it arrives (the Notifier calls it)."""

    def __init__(self, database: Any) -> None:
        self.database = database
        self.lock = threading.Lock()
        self.latest: dict[str, dict[str, Any]] = {}
        self.frames = self.undecodable = self.ignored = 0

    def __call__(self, message: Any) -> None:
        with self.lock:
            self.frames += 1
            try:
                definition = self.database.get_message_by_frame_id(message.arbitration_id)
            except KeyError:
                self.ignored += 1
                return
            try:
                self.latest[definition.name] = definition.decode(bytes(message.data))
            except Exception:  # cantools raises several decode error types
                self.undecodable += 1

    def line(self) -> str:
        with self.lock:
            parts = [
                f"{name}: " + " ".join(f"{k}={_fmt(v)}" for k, v in signals.items())
                for name, signals in sorted(self.latest.items())
            ]
            counts = (
                f"frames {self.frames}  undecodable {self.undecodable}  other ids {self.ignored}"
            )
        return " | ".join([*parts, counts]) if parts else f"waiting for frames | {counts}"


class _RawMonitor:
    """The newest data bytes per arbitration id."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.latest: dict[int, bytes] = {}
        self.frames = 0

    def __call__(self, message: Any) -> None:
        with self.lock:
            self.frames += 1
            self.latest[message.arbitration_id] = bytes(message.data)

    def line(self) -> str:
        with self.lock:
            parts = [f"{i:#05x}: {d.hex(' ')}" for i, d in sorted(self.latest.items())]
            return " | ".join([*parts, f"frames {self.frames}"])


def _fmt(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def controls_line(snapshot: Any) -> str:
    """One status line for a CanSnapshot."""
    control = snapshot.control
    line = (
        f"steering {control.steering:+.3f}  throttle {control.throttle:.3f}  "
        f"brake {control.brake:.3f}  gear {control.gear:+d}  |  frames {snapshot.frames}  "
        f"undecodable {snapshot.undecodable}"
    )
    return f"{line}  |  {snapshot.warning}" if snapshot.warning else line


def run(args: argparse.Namespace) -> int:
    import can

    from peg_studio.errors import ConfigError
    from peg_studio.input.can_source import (
        BUS_FLAGS_FIX,
        CanInput,
        load_can_config,
        load_dbc,
        open_bus,
    )

    printer = _LinePrinter(sys.stdout)
    if args.map:
        config = load_can_config(args.map).with_bus(args.interface, args.channel, args.bitrate)
        with CanInput(config) as source:
            print(f"{config.name}: {config.interface} {config.channel}", flush=True)
            _loop(lambda: controls_line(source.snapshot()), args, printer)
        return 0
    if not args.interface or not args.channel:
        raise ConfigError("give --interface and --channel (or a --map file that names them)")
    listener: _DbcMonitor | _RawMonitor
    listener = _DbcMonitor(load_dbc(Path(args.dbc))) if args.dbc else _RawMonitor()
    bus = open_bus(args.interface, args.channel, args.bitrate, fix=BUS_FLAGS_FIX)
    notifier = can.Notifier(bus, [listener], timeout=0.05)
    try:
        print(f"{args.interface} {args.channel}", flush=True)
        _loop(listener.line, args, printer)
    finally:
        notifier.stop()
        bus.shutdown()
    return 0


class _LinePrinter:
    """Redraws one line on a terminal; prints a line per update when piped."""

    def __init__(self, stream: Any) -> None:
        self.stream = stream
        self.live = stream.isatty()

    def show(self, line: str) -> None:
        if self.live:
            self.stream.write("\r\x1b[2K" + line)
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def finish(self) -> None:
        if self.live:
            self.stream.write("\n")


def _loop(make_line, args: argparse.Namespace, printer: _LinePrinter) -> None:
    deadline = time.monotonic() + args.duration if args.duration else None
    try:
        while deadline is None or time.monotonic() < deadline:
            wait = (
                args.interval
                if deadline is None
                else min(args.interval, deadline - time.monotonic())
            )
            time.sleep(max(0.0, wait))
            printer.show(make_line())
    except KeyboardInterrupt:
        pass  # Ctrl-C is how a live monitor is meant to end
    finally:
        printer.finish()
