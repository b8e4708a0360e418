"""Steering, throttle, brake and gear from a CAN bus (python-can), decoded by DBC or byte map.

A CAN input file (TOML, kind = "can") names the bus, the staleness timeout and,
per control, either a DBC message and signal (cantools) or a simple byte map
(arbitration id, byte offset, length, signedness, byte order). A python-can
Notifier thread decodes frames as they arrive into a locked latest-value
table, so the UI loop never blocks on the bus. A control with no frame for
longer than the timeout makes every control neutral and sets a warning;
frames that do not decode are counted, never fatal. Each value keeps both
the bus timestamp (the backend's clock) and the host monotonic time.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal

from peg_studio.errors import ConfigError, DeviceError
from peg_studio.input.config_files import (
    check_keys,
    get_bool,
    get_int,
    get_number,
    get_str,
    load_toml,
    suggest,
)
from peg_studio.input.control import FORWARD, NEUTRAL, REVERSE, ControlState

ROLES = ("steering", "throttle", "brake", "gear")
REQUIRED_ROLES = ("steering", "throttle")
DEFAULT_STALENESS_S = 0.2


@dataclass(frozen=True)
class ByteField:
    """A value packed in whole bytes of one frame: control = raw * scale + offset."""

    arbitration_id: int
    start: int
    length: int
    signed: bool = False
    byte_order: Literal["little", "big"] = "little"
    scale: float = 1.0
    offset: float = 0.0

    def decode(self, data: bytes) -> float:
        end = self.start + self.length
        if len(data) < end:
            raise ValueError(
                f"frame has {len(data)} bytes, the map reads bytes {self.start}..{end - 1}"
            )
        raw = int.from_bytes(data[self.start : end], self.byte_order, signed=self.signed)
        return raw * self.scale + self.offset


@dataclass(frozen=True)
class DbcField:
    """A DBC signal: control = physical value (DBC-scaled) * scale + offset."""

    message: str
    signal: str
    arbitration_id: int
    scale: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class CanConfig:
    """A validated CAN input file."""

    name: str
    interface: str
    channel: str
    bitrate: int | None
    staleness_s: float
    fields: Mapping[str, ByteField | DbcField]
    reverse_values: tuple[float, ...] = (REVERSE,)
    finish_after_s: float | None = None
    dbc_path: Path | None = None
    path: Path | None = None
    database: Any = field(default=None, compare=False, repr=False)

    def with_bus(
        self, interface: str | None = None, channel: str | None = None, bitrate: int | None = None
    ) -> CanConfig:
        """The same mapping on another bus (command-line overrides)."""
        return replace(
            self,
            interface=interface or self.interface,
            channel=channel or self.channel,
            bitrate=bitrate or self.bitrate,
        )


_TOP_KEYS = ("kind", "name", "staleness_ms", "finish_after_ms", "bus", "dbc", "signals")
_BYTE_KEYS = ("id", "start", "length", "signed", "byte_order", "scale", "offset", "reverse")
_DBC_KEYS = ("message", "signal", "scale", "offset", "reverse")


def load_dbc(path: Path) -> Any:
    import cantools

    try:
        return cantools.database.load_file(str(path))
    except FileNotFoundError:
        raise ConfigError(f"{path}: DBC file not found") from None
    except Exception as error:  # cantools raises several parse error types
        raise ConfigError(f"{path}: not a readable DBC file: {error}") from None


def _parse_field(role: str, table: Mapping[str, Any], database: Any, where: str):
    where = f"{where} [signals.{role}]"
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: must be a table")
    if role != "gear" and "reverse" in table:
        raise ConfigError(f"{where}: reverse = [...] belongs in [signals.gear]")
    scale = get_number(table, "scale", 1.0, where)
    offset = get_number(table, "offset", 0.0, where)
    if "message" in table or "signal" in table:
        check_keys(table, _DBC_KEYS, where)
        if database is None:
            raise ConfigError(f"{where}: message/signal need a [dbc] file = ... section")
        message_name = get_str(table, "message", None, where)
        signal_name = get_str(table, "signal", None, where)
        names = [m.name for m in database.messages]
        if message_name not in names:
            raise ConfigError(
                f"{where}: the DBC has no message {message_name!r}"
                f"{suggest(str(message_name), names)}; its messages: {', '.join(names)}"
            )
        message = database.get_message_by_name(message_name)
        signals = [s.name for s in message.signals]
        if signal_name not in signals:
            raise ConfigError(
                f"{where}: message {message_name} has no signal {signal_name!r}"
                f"{suggest(str(signal_name), signals)}; its signals: {', '.join(signals)}"
            )
        return DbcField(message_name, signal_name, message.frame_id, scale, offset)
    check_keys(table, _BYTE_KEYS, where)
    arbitration_id = get_int(table, "id", None, where)
    start = get_int(table, "start", None, where)
    length = get_int(table, "length", None, where)
    if arbitration_id is None or start is None or length is None:
        raise ConfigError(
            f"{where}: give either message + signal (with a DBC) or id, start and length "
            "(a byte map)"
        )
    if not 0 <= arbitration_id <= 0x1FFFFFFF:
        raise ConfigError(f"{where}: id {arbitration_id:#x} is not a CAN arbitration id")
    if not (0 <= start < 64 and 1 <= length <= 8 and start + length <= 64):
        raise ConfigError(
            f"{where}: start {start} and length {length} must lie within a frame "
            "(start >= 0, 1 <= length <= 8)"
        )
    byte_order = get_str(table, "byte_order", "little", where)
    if byte_order not in ("little", "big"):
        raise ConfigError(f'{where}: byte_order must be "little" or "big", got {byte_order!r}')
    signed = get_bool(table, "signed", False, where)
    return ByteField(arbitration_id, start, length, signed, byte_order, scale, offset)


def parse_can_config(data: Mapping[str, Any], where: str, base_dir: Path) -> CanConfig:
    check_keys(data, _TOP_KEYS, where)
    if data.get("kind") != "can":
        raise ConfigError(f'{where}: kind must be "can", got {data.get("kind")!r}')
    bus = data.get("bus", {})
    check_keys(bus, ("interface", "channel", "bitrate"), f"{where} [bus]")
    interface = get_str(bus, "interface", "socketcan", where) or "socketcan"
    channel = str(bus.get("channel", "can0"))
    bitrate = get_int(bus, "bitrate", None, where)
    staleness_ms = get_number(
        data, "staleness_ms", DEFAULT_STALENESS_S * 1000, where, low=1, high=60_000
    )
    finish_after_ms = data.get("finish_after_ms")
    if finish_after_ms is not None:
        finish_after_ms = get_number(data, "finish_after_ms", 0, where, low=1, high=3_600_000)
    dbc_table = data.get("dbc")
    database = dbc_path = None
    if dbc_table is not None:
        check_keys(dbc_table, ("file",), f"{where} [dbc]")
        file_name = get_str(dbc_table, "file", None, where)
        if not file_name:
            raise ConfigError(f'{where} [dbc]: file = "NAME.dbc" is required')
        dbc_path = (base_dir / file_name).resolve()
        database = load_dbc(dbc_path)
    signals = data.get("signals", {})
    check_keys(signals, ROLES, f"{where} [signals]")
    missing = [role for role in REQUIRED_ROLES if role not in signals]
    if missing:
        raise ConfigError(f"{where}: map at least {', '.join(missing)} in [signals.<name>]")
    fields = {role: _parse_field(role, table, database, where) for role, table in signals.items()}
    reverse = signals.get("gear", {}).get("reverse", [REVERSE])
    if not isinstance(reverse, list) or not all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in reverse
    ):
        raise ConfigError(f"{where} [signals.gear]: reverse must be a list of raw gear values")
    return CanConfig(
        name=get_str(data, "name", "CAN bus", where) or "CAN bus",
        interface=interface,
        channel=channel,
        bitrate=bitrate,
        staleness_s=staleness_ms / 1000.0,
        fields=MappingProxyType(fields),
        reverse_values=tuple(float(v) for v in reverse),
        finish_after_s=finish_after_ms / 1000.0 if finish_after_ms is not None else None,
        dbc_path=dbc_path,
        database=database,
    )


def load_can_config(path: Path | str) -> CanConfig:
    """Read and validate a CAN input file; a DBC it names is resolved beside it."""
    path = Path(path)
    config = parse_can_config(load_toml(path), str(path), path.parent)
    return replace(config, path=path)


class FrameDecoder:
    """Frames -> control values by role; unknown ids are ignored, bad frames raise ValueError."""

    def __init__(self, config: CanConfig) -> None:
        self.config = config
        self._by_id: dict[int, list[tuple[str, ByteField | DbcField]]] = {}
        for role, spec in config.fields.items():
            self._by_id.setdefault(spec.arbitration_id, []).append((role, spec))

    def decode(self, arbitration_id: int, data: bytes) -> dict[str, float] | None:
        """Control values carried by this frame, or None when no control uses its id."""
        specs = self._by_id.get(arbitration_id)
        if specs is None:
            return None
        values: dict[str, float] = {}
        physical: dict[str, Any] | None = None
        for role, spec in specs:
            if isinstance(spec, DbcField):
                if physical is None:
                    physical = self._decode_dbc(arbitration_id, data)
                value = float(physical[spec.signal]) * spec.scale + spec.offset
            else:
                value = spec.decode(bytes(data))
            if not math.isfinite(value):
                raise ValueError(f"{role} decoded to {value}")
            values[role] = value
        return values

    def _decode_dbc(self, arbitration_id: int, data: bytes) -> dict[str, Any]:
        from cantools.database.errors import DecodeError

        message = self.config.database.get_message_by_frame_id(arbitration_id)
        try:
            return message.decode(bytes(data), decode_choices=False)
        except (DecodeError, ValueError, KeyError, IndexError) as error:
            raise ValueError(str(error)) from None

    def control(self, values: Mapping[str, float]) -> ControlState:
        gear = values.get("gear")
        return ControlState(
            steering=values.get("steering", 0.0),
            throttle=values.get("throttle", 0.0),
            brake=values.get("brake", 0.0),
            gear=REVERSE if gear is not None and gear in self.config.reverse_values else FORWARD,
        )


@dataclass(frozen=True)
class CanSnapshot:
    """The controls as of `host_ns`, with what the person should be told."""

    control: ControlState
    values: Mapping[str, float]
    stale: bool
    warning: str
    bus_timestamp: float | None
    host_ns: int
    frames: int
    decoded: int
    undecodable: int
    ignored: int
    last_error: str
    last_frame_ns: int | None
    """Host monotonic time of the newest decoded frame (None before the first)."""

    def to_raw(self) -> dict[str, Any]:
        return {
            "can": dict(self.values),
            "stale": self.stale,
            "bus_timestamp": self.bus_timestamp,
            "host_monotonic_ns": self.host_ns,
            "frames": self.frames,
            "undecodable": self.undecodable,
        }


class CanReceiver:
    """A python-can listener: decodes in the Notifier's thread, hands out snapshots."""

    def __init__(self, config: CanConfig, clock_ns=time.monotonic_ns) -> None:
        self.config = config
        self.decoder = FrameDecoder(config)
        self._clock_ns = clock_ns
        self._lock = threading.Lock()
        self._values: dict[str, float] = {}
        self._seen_ns: dict[str, int] = {}
        self._bus_timestamp: float | None = None
        self.frames = self.decoded = self.undecodable = self.ignored = 0
        self.last_error = ""
        self.started_ns = clock_ns()

    def __call__(self, message: Any) -> None:
        """Listener entry point (python-can accepts a callable)."""
        self.on_message(
            message.arbitration_id, message.data, message.timestamp, message.is_error_frame
        )

    def on_message(
        self, arbitration_id: int, data: bytes, bus_timestamp: float, is_error_frame: bool = False
    ) -> None:
        host_ns = self._clock_ns()
        with self._lock:
            self.frames += 1
            if is_error_frame:
                self.undecodable += 1
                self.last_error = "error frame"
                return
            try:
                values = self.decoder.decode(arbitration_id, data)
            except ValueError as error:
                self.undecodable += 1
                self.last_error = f"id {arbitration_id:#x}: {error}"
                return
            if values is None:
                self.ignored += 1
                return
            self.decoded += 1
            self._values.update(values)
            for role in values:
                self._seen_ns[role] = host_ns
            self._bus_timestamp = bus_timestamp

    def snapshot(self) -> CanSnapshot:
        now = self._clock_ns()
        timeout_ns = int(self.config.staleness_s * 1e9)
        with self._lock:
            watched = [role for role in self.config.fields if role != "gear"]
            late = [
                role
                for role in watched
                if now - self._seen_ns.get(role, self.started_ns) > timeout_ns
            ]
            never = [role for role in watched if role not in self._seen_ns]
            values = dict(self._values)
            stale = bool(late) or bool(never)
            warning = ""
            if late:
                newest = max((self._seen_ns.get(r, self.started_ns) for r in late), default=now)
                age_ms, timeout_ms = (now - newest) / 1e6, self.config.staleness_s * 1000
                warning = (
                    f"CAN {self.config.channel}: no {', '.join(late)} frame for {age_ms:.0f} ms "
                    f"(timeout {timeout_ms:.0f} ms): controls neutral"
                )
            elif never:
                warning = f"CAN {self.config.channel}: waiting for {', '.join(never)} frames"
            if self.undecodable:
                warning = (warning + "; " if warning else "") + (
                    f"{self.undecodable} undecodable frame(s), last: {self.last_error}"
                )
            return CanSnapshot(
                control=NEUTRAL if stale else self.decoder.control(values),
                values=values,
                stale=stale,
                warning=warning,
                bus_timestamp=self._bus_timestamp,
                host_ns=now,
                frames=self.frames,
                decoded=self.decoded,
                undecodable=self.undecodable,
                ignored=self.ignored,
                last_error=self.last_error,
                last_frame_ns=max(self._seen_ns.values()) if self._seen_ns else None,
            )


BUS_FLAGS_FIX = "check --interface, --channel and --bitrate"


def open_bus(
    interface: str,
    channel: str,
    bitrate: int | None = None,
    *,
    fix: str = "check the [bus] section of the CAN input file",
) -> Any:
    """A python-can bus; failures become a DeviceError naming the interface, channel and `fix`."""
    import can

    kwargs: dict[str, Any] = {"interface": interface, "channel": channel}
    if bitrate is not None and interface != "virtual":
        kwargs["bitrate"] = bitrate
    try:
        return can.Bus(**kwargs)
    except (can.CanError, OSError, ValueError, ImportError, NotImplementedError) as error:
        raise DeviceError(
            f"cannot open CAN interface {interface!r} channel {channel!r}: {error}; {fix}"
        ) from None


class CanInput:
    """A bus, a Notifier thread and a CanReceiver; `snapshot()` never blocks on the bus."""

    def __init__(self, config: CanConfig, bus: Any = None, clock_ns=time.monotonic_ns) -> None:
        import can

        self.config = config
        self.receiver = CanReceiver(config, clock_ns)
        self.bus = (
            bus if bus is not None else open_bus(config.interface, config.channel, config.bitrate)
        )
        self._owns_bus = bus is None
        self.notifier = can.Notifier(self.bus, [self.receiver], timeout=0.05)
        self._closed = False

    def snapshot(self) -> CanSnapshot:
        return self.receiver.snapshot()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self.notifier.stop()
        if self._owns_bus:
            self.bus.shutdown()

    def __enter__(self) -> CanInput:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
