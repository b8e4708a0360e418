"""`peg-studio can-monitor`: controls, DBC signals or raw frames decoded live from a bus.

The output is a block of short lines (one per control, message or id),
redrawn in place on a terminal and printed block by block when piped.
`--discover` watches the bus while the person holds still and then while they
move the wheel and pedals, and lists the ids (and DBC signals) that changed
only with the movement: what an input file should map. `--calibrate` (with
`--map`) measures the steering's centre and both locks and writes them into
the input file.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from peg_studio.commands import real_number, whole_number

HELP = "show steering, throttle, brake and gear decoded live from a CAN bus"
MAX_LINE = 160
"""Characters of a line when the output is not a terminal (a terminal's own width otherwise)."""
CALIBRATION_MIN_S = 0.3
"""Each calibration step watches the wheel at least this long before it is confirmed."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--interface", help="python-can interface (socketcan, pcan, udp_multicast, ...)"
    )
    parser.add_argument("--channel", help="bus channel (can0, PCAN_USBBUS1, a multicast group)")
    parser.add_argument(
        "--bitrate", type=whole_number(1), help="bit rate in bit/s (where the interface needs it)"
    )
    mapping = parser.add_mutually_exclusive_group()
    mapping.add_argument(
        "--map",
        metavar="FILE",
        help='a CAN input file (kind = "can": DBC or byte map); prints the controls',
    )
    mapping.add_argument(
        "--dbc", metavar="FILE", action="append", help="a DBC file (repeatable); every signal"
    )
    parser.add_argument(
        "--strict",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="refuse DBCs with overlapping signals (--no-strict loads them; default strict)",
    )
    parser.add_argument(
        "--discover",
        action="store_true",
        help="list the ids and signals that change while you move the wheel and pedals",
    )
    parser.add_argument(
        "--baseline",
        type=real_number(0, low_open=True),
        default=2.0,
        help="--discover: seconds to hold still first (what changes on its own; default 2)",
    )
    parser.add_argument(
        "--calibrate",
        action="store_true",
        help="with --map: measure the steering's centre and locks and save them to the file",
    )
    parser.add_argument(
        "--duration",
        type=real_number(0),
        default=0.0,
        help="stop after this many seconds (0: until Ctrl-C; --discover: 10)",
    )
    parser.add_argument(
        "--interval",
        type=real_number(0, low_open=True),
        default=0.2,
        help="seconds between updates (default 0.2)",
    )


_PROCESS_LOCAL_NOTE = (
    "python-can's {!r} interface hears only buses in this process: frames another program "
    "sends never arrive (use udp_multicast or a real bus)"
)


def _fmt(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


class _DbcMonitor:
    """Every message of the DBCs decoded as it arrives (the Notifier calls it)."""

    def __init__(self, databases: list[Any]) -> None:
        self.by_id: dict[int, Any] = {}
        for database in databases:
            for message in database.messages:
                self.by_id.setdefault(message.frame_id, message)
        self.lock = threading.Lock()
        self.latest: dict[int, dict[str, Any]] = {}
        self.frames = self.undecodable = self.ignored = 0

    def __call__(self, message: Any) -> None:
        with self.lock:
            self.frames += 1
            definition = self.by_id.get(message.arbitration_id)
            if definition is None:
                self.ignored += 1
                return
            try:
                self.latest[message.arbitration_id] = definition.decode(bytes(message.data))
            except Exception:  # cantools raises several decode error types; counted
                self.undecodable += 1

    def lines(self) -> list[str]:
        with self.lock:
            latest = sorted(self.latest.items())
            counts = (
                f"frames {self.frames}  undecodable {self.undecodable}  other ids {self.ignored}"
            )
        if not latest:
            return [f"waiting for frames | {counts}"]
        rows = []
        for frame_id, signals in latest:
            definition = self.by_id[frame_id]
            values = "  ".join(
                f"{name}={_fmt(value)}"
                + (f" {unit}" if (unit := definition.get_signal_by_name(name).unit) else "")
                for name, value in signals.items()
            )
            rows.append(f"{definition.name} ({frame_id:#05x}): {values}")
        return [*rows, counts]


class _RawMonitor:
    """The newest data bytes per arbitration id."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.latest: dict[int, bytes] = {}
        self.counts: dict[int, int] = {}
        self.frames = 0

    def __call__(self, message: Any) -> None:
        with self.lock:
            self.frames += 1
            self.latest[message.arbitration_id] = bytes(message.data)
            self.counts[message.arbitration_id] = self.counts.get(message.arbitration_id, 0) + 1

    def lines(self) -> list[str]:
        with self.lock:
            rows = [
                f"{i:#05x}: {d.hex(' ')}  ({self.counts[i]} frames)"
                for i, d in sorted(self.latest.items())
            ]
            return [*rows, f"frames {self.frames}"]


def controls_lines(snapshot: Any, config: Any) -> list[str]:
    """One line per control of a CanSnapshot, then the counts and any warning."""
    control = snapshot.control
    shown = {
        "steering": f"{control.steering:+.3f}",
        "throttle": f"{control.throttle:.3f}",
        "brake": f"{control.brake:.3f}",
        "gear": f"{control.gear:+d} ({snapshot.gear_mode})",
    }
    lines = []
    for role in ("steering", "throttle", "brake", "gear"):
        mapped = config.controls.get(role)
        if mapped is None:
            lines.append(f"{role:<9}{shown[role]:>14}   (not mapped)")
            continue
        value = snapshot.values.get(role)
        age = snapshot.ages_ms.get(role)
        source = f"{mapped.describe()} = {_fmt(value)}" if value is not None else mapped.describe()
        state = "never seen" if age is None else f"{age:.0f} ms ago"
        if role in snapshot.stale_roles:
            state += " STALE"
        lines.append(f"{role:<9}{shown[role]:>14}   {source}   {state}")
    lines.append(
        f"frames {snapshot.frames}  decoded {snapshot.decoded}  undecodable "
        f"{snapshot.undecodable}  other ids {snapshot.ignored}"
    )
    if snapshot.warning:
        lines.append(snapshot.warning)
    return lines


class _Printer:
    """Redraws a block of lines in place on a terminal; prints each block when piped."""

    def __init__(self, stream: Any) -> None:
        self.stream = stream
        self.live = stream.isatty()
        self.drawn = 0

    def width(self) -> int:
        return shutil.get_terminal_size((MAX_LINE, 24)).columns - 1 if self.live else MAX_LINE

    def show(self, lines: list[str]) -> None:
        width = self.width()
        lines = [line if len(line) <= width else line[: width - 1] + "…" for line in lines]
        if self.live:
            up = f"\x1b[{self.drawn}F" if self.drawn else ""
            self.stream.write(up + "".join(f"\x1b[2K{line}\n" for line in lines) + "\x1b[J")
            self.drawn = len(lines)
        else:
            self.stream.write("\n".join(lines) + "\n\n")
        self.stream.flush()


def run(args: argparse.Namespace) -> int:
    import can

    from peg_studio.errors import ConfigError
    from peg_studio.input.can_source import (
        BUS_FLAGS_FIX,
        BusOptions,
        CanInput,
        load_can_config,
        load_dbc,
        open_bus,
    )

    printer = _Printer(sys.stdout)
    if args.calibrate and not args.map:
        raise ConfigError(
            "--calibrate needs --map FILE: the input file the calibration is saved in"
        )
    if args.map:
        config = load_can_config(args.map).with_bus(args.interface, args.channel, args.bitrate)
        with CanInput(config) as source:
            print(f"{config.name}: {config.bus.describe()}", flush=True)
            if args.calibrate:
                calibrate_steering(source, Path(args.map), lambda: input(), print)
            elif args.discover:
                _discover(source.notifier, list(config.databases), args)
            else:

                def lines() -> list[str]:
                    dead = source.receiver.dead_input()
                    return controls_lines(source.snapshot(), config) + ([dead] if dead else [])

                _loop(lines, args, printer)
        return 0
    if not args.interface or not args.channel:
        raise ConfigError("give --interface and --channel (or a --map file that names them)")
    databases = [load_dbc(Path(name), args.strict) for name in args.dbc or []]
    options = BusOptions(interface=args.interface, channel=args.channel, bitrate=args.bitrate)
    bus = open_bus(options, fix=BUS_FLAGS_FIX)
    notifier = can.Notifier(bus, [], timeout=0.05)
    try:
        print(options.describe(), flush=True)
        if args.discover:
            _discover(notifier, databases, args)
        else:
            listener: _DbcMonitor | _RawMonitor
            listener = _DbcMonitor(databases) if databases else _RawMonitor()
            notifier.add_listener(listener)
            alone = "" if options.crosses_processes else _PROCESS_LOCAL_NOTE.format(args.interface)

            def lines() -> list[str]:
                shown = listener.lines()
                return [*shown, alone] if alone and not listener.frames else shown

            _loop(lines, args, printer)
    finally:
        notifier.stop()
        bus.shutdown()
    return 0


def _loop(make_lines: Callable[[], list[str]], args: argparse.Namespace, printer: _Printer) -> None:
    deadline = time.monotonic() + args.duration if args.duration else None
    try:
        while deadline is None or time.monotonic() < deadline:
            wait = (
                args.interval
                if deadline is None
                else min(args.interval, deadline - time.monotonic())
            )
            time.sleep(max(0.0, wait))
            printer.show(make_lines())
    except KeyboardInterrupt:
        pass  # Ctrl-C is how a live monitor is meant to end


class Discovery:
    """What changed on the bus, per id (which bytes) and per DBC signal (its range), by phase."""

    def __init__(self, databases: list[Any]) -> None:
        self.by_id: dict[int, Any] = {}
        for database in databases:
            for message in database.messages:
                self.by_id.setdefault(message.frame_id, message)
        self.lock = threading.Lock()
        self.phase = "baseline"
        self.first: dict[tuple[str, int], bytes] = {}
        self.changed: dict[tuple[str, int], set[int]] = {}
        self.frames: dict[tuple[str, int], int] = {}
        self.ranges: dict[tuple[str, int, str], list[float]] = {}

    def __call__(self, message: Any) -> None:
        data = bytes(message.data)
        with self.lock:
            key = (self.phase, message.arbitration_id)
            self.frames[key] = self.frames.get(key, 0) + 1
            first = self.first.setdefault(key, data)
            changed = self.changed.setdefault(key, set())
            changed.update(i for i, (a, b) in enumerate(zip(first, data, strict=False)) if a != b)
            definition = self.by_id.get(message.arbitration_id)
            if definition is None:
                return
            try:
                values = definition.decode(data, decode_choices=False)
            except Exception:  # an undecodable frame tells nothing about its signals
                return
            for name, value in values.items():
                low_high = self.ranges.setdefault((self.phase, message.arbitration_id, name), [])
                number = float(value)
                if low_high:
                    low_high[0], low_high[1] = min(low_high[0], number), max(low_high[1], number)
                else:
                    low_high.extend((number, number))

    def report(self, moving_s: float) -> list[str]:
        """The ids whose bytes changed only while moving, and their DBC signals' ranges."""
        with self.lock:
            lines = []
            moving = sorted(i for phase, i in self.frames if phase == "moving")
            for frame_id in moving:
                by_movement = self.changed.get(("moving", frame_id), set())
                on_its_own = self.changed.get(("baseline", frame_id), set())
                moved = sorted(by_movement - on_its_own)
                if not moved:
                    continue
                rate = self.frames[("moving", frame_id)] / moving_s
                definition = self.by_id.get(frame_id)
                name = f" {definition.name}" if definition is not None else ""
                lines.append(
                    f"{frame_id:#05x}{name}: bytes {', '.join(map(str, moved))} changed "
                    f"({rate:.0f} frames/s)"
                )
                if definition is None:
                    continue
                for signal in definition.signals:
                    span = self.ranges.get(("moving", frame_id, signal.name))
                    still = self.ranges.get(("baseline", frame_id, signal.name))
                    if not span or span[0] == span[1] or (still and still[0] != still[1]):
                        continue
                    unit = f" {signal.unit}" if signal.unit else ""
                    lines.append(
                        f"    {signal.name}: {span[0]:g} .. {span[1]:g}{unit}  "
                        f'(message = "{definition.name}", signal = "{signal.name}")'
                    )
            if not lines:
                lines.append(
                    "nothing changed with the movement: is this the bus the wheel and "
                    "pedals are on?"
                )
            return lines


def _discover(notifier: Any, databases: list[Any], args: argparse.Namespace) -> None:
    discovery = Discovery(databases)
    notifier.add_listener(discovery)
    moving_s = args.duration or 10.0
    print(f"Hold the wheel and the pedals still for {args.baseline:g} s ...", flush=True)
    time.sleep(args.baseline)
    with discovery.lock:
        discovery.phase = "moving"
    print(
        f"Now turn the wheel to both locks and press each pedal, for {moving_s:g} s ...",
        flush=True,
    )
    time.sleep(moving_s)
    print("Changed only while you moved (ids, bytes; DBC signals and their ranges):")
    for line in discovery.report(moving_s):
        print(line)


def _confirm_then_set(confirm: Callable[[], object], done: threading.Event) -> None:
    confirm()
    done.set()


def calibrate_steering(
    source: Any,
    path: Path,
    confirm: Callable[[], object],
    say: Callable[[str], object],
    sample_s: float = 0.02,
) -> dict[str, float]:
    """Measure the steering signal at its centre and both locks and save them into the
    input file's [signals.steering]: the steps of the wheel's calibration, on the bus.

    `confirm` returns when the person confirms a step (Enter); each step watches the
    signal until then (at least CALIBRATION_MIN_S) and keeps its farthest value.
    """
    from peg_studio.errors import ConfigError, DeviceError
    from peg_studio.input.can_source import set_table_values

    if "steering" not in source.config.controls:
        raise ConfigError(f"{path}: no [signals.steering] to calibrate")
    steps = (
        ("centre", "Let go of the wheel so that it is centred, then press Enter."),
        ("left", "Turn the wheel all the way to the left lock, then press Enter."),
        ("right", "Turn the wheel all the way to the right lock, then press Enter."),
    )
    found: dict[str, float] = {}
    for name, prompt in steps:
        say(prompt)
        seen: list[float] = []
        done = threading.Event()
        waiter = threading.Thread(target=_confirm_then_set, args=(confirm, done), daemon=True)
        started = time.monotonic()
        waiter.start()
        while not done.is_set() or time.monotonic() - started < CALIBRATION_MIN_S:
            value = source.snapshot().values.get("steering")
            if value is not None:
                seen.append(value)
            time.sleep(sample_s)
        if not seen:
            raise DeviceError(
                f"no steering frame during the calibration: {source.snapshot().warning}"
            )
        centre = found.get("centre", seen[-1])
        found[name] = seen[-1] if name == "centre" else max(seen, key=lambda v: abs(v - centre))
    if min(abs(found["left"] - found["centre"]), abs(found["right"] - found["centre"])) == 0:
        raise DeviceError("the steering signal did not move to a lock: calibrate again")
    if (found["left"] - found["centre"]) * (found["right"] - found["centre"]) > 0:
        raise DeviceError("both locks lie on the same side of the centre: calibrate again")
    set_table_values(path, "signals.steering", found)
    say(
        f"Saved to {path}: centre {found['centre']:g}, left {found['left']:g}, "
        f"right {found['right']:g}."
    )
    return found
