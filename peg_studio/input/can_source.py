"""Steering, throttle, brake and gear from a CAN bus (python-can), decoded by DBC or byte map.

A CAN input file (TOML, kind = "can") names the bus (`[bus]`: interface,
channel, bit rates, CAN FD, filters and any keyword the python-can interface
takes), the DBC files (`[dbc]`, one or several, strict or not) and, per control,
either a DBC signal (a message chosen by name or by frame id) or a simple byte
map (arbitration id, byte offset, length, signedness, byte order). A python-can
Notifier thread decodes frames as they arrive into a locked latest-value table,
so the UI loop never blocks on the bus. Each control has its own staleness
timeout: a control with no frame for longer than its timeout makes every
control neutral and sets a warning. Frames that do not decode are counted per
id, never fatal. Each value keeps both the bus timestamp (the backend's clock)
and the host monotonic time. Steering may be calibrated in the signal's own
units (centre and both locks, `calibrate_steering` writes them into the file);
the gear signal's values or DBC choice names map to forward, reverse, neutral
or park (neutral and park never drive: no throttle; park holds the brake).
"""

from __future__ import annotations

import math
import os
import re
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal, cast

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
GEAR_MODES = ("forward", "reverse", "neutral", "park")
DEFAULT_GEARS: Mapping[float, str] = MappingProxyType({float(REVERSE): "reverse"})
"""Without a `gears` table, raw gear -1 is reverse and every other value forward."""
RAW_LOG_FORMATS = ("blf", "asc", "off")
BUS_FLAGS_FIX = "check --interface, --channel and --bitrate"
DEAD_INPUT_S = 3.0
"""Seconds from opening the bus without a decoded frame before the input is called dead."""
UDP_RECEIVE_BUFFER_BYTES = 4 * 1024 * 1024
"""The receive queue asked of the kernel for a udp_multicast bus (it caps it at
net.core.rmem_max): the default 208 KiB holds under 30 ms of a 10,000 frames/s bus, less
than a loaded machine may keep the receiving thread waiting."""
PROCESS_LOCAL_INTERFACES = frozenset({"virtual"})
"""python-can interfaces whose buses reach only other buses of the same process."""

INTERFACE_DRIVERS: Mapping[str, str] = MappingProxyType(
    {
        "kvaser": "Kvaser's CANlib driver (kvaser.com; on Linux the linuxcan package)",
        "pcan": "PEAK's PCAN-Basic library (peak-system.com; on Linux libpcanbasic)",
        "vector": "Vector's XL Driver Library (Windows only)",
        "ixxat": "HMS IXXAT's VCI driver (Windows; on Linux the ECI driver)",
        "neovi": "python-ics (pip install python-ics) and Intrepid's libicsneo",
        "gs_usb": "gs_usb (pip install gs_usb) and libusb",
        "cantact": "cantact (pip install cantact)",
        "slcan": "pyserial (pip install pyserial)",
        "serial": "pyserial (pip install pyserial)",
        "seeedstudio": "pyserial (pip install pyserial)",
        "robotell": "pyserial (pip install pyserial)",
        "canalystii": "canalystii (pip install canalystii)",
        "nixnet": "NI-XNET (Windows only)",
        "nican": "NI-CAN (Windows only)",
        "systec": "SYS TEC's USB-CANmodul driver (Windows only)",
        "etas": "ETAS BOA (Windows only)",
        "usb2can": "8devices' usb2can library (Windows only)",
        "socketcan": "Linux SocketCAN (a kernel with CAN, the interface up: "
        "ip link set can0 up type can bitrate 500000)",
        "udp_multicast": "msgpack (pip install msgpack)",
        "socketcand": "a socketcand daemon: give its host and port in [bus]",
    }
)


@dataclass(frozen=True)
class ByteField:
    """A value packed in whole bytes of one frame: value = raw * scale + offset."""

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
    """A DBC signal: value = physical value (DBC-scaled) * scale + offset."""

    message: str
    signal: str
    arbitration_id: int
    scale: float = 1.0
    offset: float = 0.0
    dbc: str = ""
    """The DBC file (name) the message comes from."""
    definition: Any = field(default=None, compare=False, repr=False)
    """The cantools message that decodes the frame."""


@dataclass(frozen=True)
class SteeringLocks:
    """A calibrated steering signal: its value at the centre and at both locks."""

    centre: float
    left: float
    right: float

    def normalize(self, value: float) -> float:
        """-1 at the left lock, 0 at the centre, +1 at the right lock (either sign convention)."""
        toward_right = self.right - self.centre
        if (value - self.centre) * toward_right >= 0:
            return (value - self.centre) / toward_right
        return -(value - self.centre) / (self.left - self.centre)


@dataclass(frozen=True)
class Control:
    """One control's source, its own staleness timeout, and how its value becomes a control."""

    role: str
    source: ByteField | DbcField
    staleness_s: float = DEFAULT_STALENESS_S
    locks: SteeringLocks | None = None
    gears: Mapping[float, str] = field(default_factory=lambda: DEFAULT_GEARS)
    """Gear only: raw value -> one of GEAR_MODES (values not listed drive forward)."""

    @property
    def arbitration_id(self) -> int:
        return self.source.arbitration_id

    def value(self, raw: float) -> float:
        """The control's value from the signal's (scaled) value: calibrated steering in [-1, 1]."""
        return self.locks.normalize(raw) if self.locks is not None else raw

    def describe(self) -> str:
        """Where the control comes from, for monitors: "STEERING.SteeringAngle" or "0x100[0:2]"."""
        source = self.source
        if isinstance(source, DbcField):
            return f"{source.message}.{source.signal}"
        return f"{source.arbitration_id:#05x}[{source.start}:{source.start + source.length}]"


@dataclass(frozen=True)
class BusOptions:
    """The `[bus]` section: what `can.Bus` is opened with."""

    interface: str = "socketcan"
    channel: str = "can0"
    bitrate: int | None = None
    fd: bool = False
    data_bitrate: int | None = None
    receive_own_messages: bool = False
    filters: tuple[tuple[int, int, bool], ...] = ()
    """(id, mask, extended) acceptance filters; empty: every frame."""
    extra: Mapping[str, Any] = field(default_factory=dict)
    """Further keywords for the python-can interface (port, host, app_name, ...)."""

    @property
    def crosses_processes(self) -> bool:
        return self.interface not in PROCESS_LOCAL_INTERFACES

    def kwargs(self) -> dict[str, Any]:
        """Keywords for `can.Bus`: only those given (interfaces reject some they do not know)."""
        kwargs: dict[str, Any] = {"interface": self.interface, "channel": self.channel}
        if self.bitrate is not None and self.interface != "virtual":
            kwargs["bitrate"] = self.bitrate
        if self.fd:
            kwargs["fd"] = True
            if self.data_bitrate is not None and self.interface != "virtual":
                kwargs["data_bitrate"] = self.data_bitrate
        if self.receive_own_messages:
            kwargs["receive_own_messages"] = True
        if self.filters:
            kwargs["can_filters"] = [
                {"can_id": can_id, "can_mask": mask, "extended": extended}
                for can_id, mask, extended in self.filters
            ]
        return {**kwargs, **self.extra}

    def describe(self) -> str:
        return f"{self.interface} {self.channel}"


@dataclass(frozen=True)
class CanConfig:
    """A validated CAN input file."""

    name: str
    bus: BusOptions
    controls: Mapping[str, Control]
    finish_after_s: float | None = None
    dbc_paths: tuple[Path, ...] = ()
    raw_log: str = "blf"
    """How the raw frames of each take are logged beside its session: blf, asc or off."""
    path: Path | None = None
    databases: tuple[Any, ...] = field(default=(), compare=False, repr=False)
    """The cantools databases of `dbc_paths`, in order."""

    @property
    def interface(self) -> str:
        return self.bus.interface

    @property
    def channel(self) -> str:
        return self.bus.channel

    def with_bus(
        self, interface: str | None = None, channel: str | None = None, bitrate: int | None = None
    ) -> CanConfig:
        """The same mapping on another bus (command-line overrides)."""
        bus = replace(
            self.bus,
            interface=interface or self.bus.interface,
            channel=channel or self.bus.channel,
            bitrate=bitrate or self.bus.bitrate,
        )
        return replace(self, bus=bus)

    def with_staleness(self, seconds: float) -> CanConfig:
        """Every control with the same timeout (tests, monitors)."""
        controls = {role: replace(c, staleness_s=seconds) for role, c in self.controls.items()}
        return replace(self, controls=MappingProxyType(controls))


_TOP_KEYS = (
    "kind",
    "name",
    "staleness_ms",
    "finish_after_ms",
    "raw_log",
    "bus",
    "dbc",
    "signals",
)
_BUS_TYPED = ("interface", "channel", "bitrate", "fd", "data_bitrate", "receive_own_messages")
_COMMON_KEYS = ("scale", "offset", "staleness_ms")
_BYTE_KEYS = ("id", "start", "length", "signed", "byte_order", *_COMMON_KEYS)
_DBC_KEYS = ("message", "id", "signal", "dbc", *_COMMON_KEYS)
_STEERING_KEYS = ("centre", "left", "right")
_GEAR_KEYS = ("gears",)


def load_dbc(path: Path, strict: bool = True) -> Any:
    """A cantools database; `strict` refuses DBCs with overlapping or out-of-frame signals."""
    import cantools

    try:
        return cantools.database.load_file(str(path), strict=strict)
    except FileNotFoundError:
        raise ConfigError(f"{path}: DBC file not found") from None
    except Exception as error:  # cantools raises several parse error types
        hint = "; strict = false in [dbc] loads it anyway" if strict else ""
        raise ConfigError(f"{path}: not a readable DBC file: {error}{hint}") from None


def _parse_bus(bus: Any, where: str) -> BusOptions:
    where = f"{where} [bus]"
    if not isinstance(bus, dict):
        raise ConfigError(f"{where}: must be a table")
    filters = []
    for index, item in enumerate(bus.get("filters", [])):
        place = f"{where} filters[{index}]"
        if not isinstance(item, dict):
            raise ConfigError(f"{place}: each filter is a table {{ id = 0x100, mask = 0x7FF }}")
        check_keys(item, ("id", "mask", "extended"), place)
        can_id = get_int(item, "id", None, place)
        if can_id is None:
            raise ConfigError(f"{place}: id is required")
        mask = get_int(item, "mask", 0x1FFFFFFF if item.get("extended") else 0x7FF, place)
        filters.append((can_id, int(mask or 0), get_bool(item, "extended", False, place)))
    data_bitrate = get_int(bus, "data_bitrate", None, where)
    fd = get_bool(bus, "fd", data_bitrate is not None, where)
    if data_bitrate is not None and not fd:
        raise ConfigError(f"{where}: data_bitrate is for CAN FD: set fd = true or remove it")
    extra = {k: v for k, v in bus.items() if k not in (*_BUS_TYPED, "filters")}
    return BusOptions(
        interface=get_str(bus, "interface", "socketcan", where) or "socketcan",
        channel=str(bus.get("channel", "can0")),
        bitrate=get_int(bus, "bitrate", None, where),
        fd=fd,
        data_bitrate=data_bitrate,
        receive_own_messages=get_bool(bus, "receive_own_messages", False, where),
        filters=tuple(filters),
        extra=MappingProxyType(extra),
    )


def _parse_dbcs(table: Any, where: str, base_dir: Path) -> dict[str, tuple[Path, Any]]:
    """The `[dbc]` section: file = "x.dbc" or files = [...], strict = true; by file name."""
    where = f"{where} [dbc]"
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: must be a table")
    check_keys(table, ("file", "files", "strict"), where)
    names = table.get("files", [])
    if "file" in table:
        names = [table["file"], *names]
    if not names or not all(isinstance(n, str) and n for n in names):
        raise ConfigError(f'{where}: file = "NAME.dbc" (or files = ["A.dbc", "B.dbc"]) is required')
    strict = get_bool(table, "strict", True, where)
    databases: dict[str, tuple[Path, Any]] = {}
    for name in names:
        path = (base_dir / name).resolve()
        if path.name in databases:
            raise ConfigError(f"{where}: {path.name} is named twice")
        databases[path.name] = (path, load_dbc(path, strict))
    return databases


def _find_message(
    table: Mapping[str, Any], databases: Mapping[str, tuple[Path, Any]], where: str
) -> tuple[str, Any]:
    """The (DBC file name, cantools message) a signal table names by message name or frame id."""
    chosen = get_str(table, "dbc", None, where)
    if chosen is not None:
        if chosen not in databases:
            raise ConfigError(
                f"{where}: dbc = {chosen!r} is not one of [dbc]'s files "
                f"{suggest(chosen, databases)}({', '.join(databases)})"
            )
        databases = {chosen: databases[chosen]}
    name = get_str(table, "message", None, where)
    frame_id = get_int(table, "id", None, where)
    if (name is None) == (frame_id is None):
        raise ConfigError(f'{where}: name the DBC message by message = "NAME" or by id = 0x...')
    found = []
    for file_name, (_, database) in databases.items():
        for message in database.messages:
            if message.name == name or (frame_id is not None and message.frame_id == frame_id):
                found.append((file_name, message))
    if not found:
        every = [m.name for _, db in databases.values() for m in db.messages]
        wanted = repr(name) if name is not None else f"with id {frame_id:#x}"
        raise ConfigError(
            f"{where}: no DBC message {wanted}{suggest(str(name), every) if name else ''}; "
            f"messages: {', '.join(every)}"
        )
    if len(found) > 1:
        places = ", ".join(f"{m.name} in {f}" for f, m in found)
        fix = 'add dbc = "FILE.dbc"' if len(databases) > 1 else 'choose by message = "NAME"'
        raise ConfigError(f"{where}: the message is ambiguous ({places}); {fix}")
    return found[0]


def _parse_source(
    table: Mapping[str, Any],
    databases: Mapping[str, tuple[Path, Any]],
    where: str,
    extra_keys: Sequence[str],
) -> ByteField | DbcField:
    scale = get_number(table, "scale", 1.0, where)
    offset = get_number(table, "offset", 0.0, where)
    if "signal" in table or "message" in table:
        check_keys(table, (*_DBC_KEYS, *extra_keys), where)
        if not databases:
            raise ConfigError(f"{where}: message/signal need a [dbc] file = ... section")
        file_name, message = _find_message(table, databases, where)
        signal_name = get_str(table, "signal", None, where)
        signals = [s.name for s in message.signals]
        if signal_name not in signals:
            raise ConfigError(
                f"{where}: message {message.name} has no signal {signal_name!r}"
                f"{suggest(str(signal_name), signals)}; its signals: {', '.join(signals)}"
            )
        return DbcField(
            message.name, str(signal_name), message.frame_id, scale, offset, file_name, message
        )
    check_keys(table, (*_BYTE_KEYS, *extra_keys), where)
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


def _parse_locks(table: Mapping[str, Any], where: str) -> SteeringLocks | None:
    given = [key for key in _STEERING_KEYS if key in table]
    if not given:
        return None
    if "left" not in table or "right" not in table:
        raise ConfigError(
            f"{where}: a calibrated steering needs left and right (the values at both locks; "
            "peg-studio can-monitor --map FILE --calibrate measures them)"
        )
    left, right = get_number(table, "left", 0, where), get_number(table, "right", 0, where)
    centre = get_number(table, "centre", (left + right) / 2, where)
    if not (min(left, right) < centre < max(left, right)):
        raise ConfigError(
            f"{where}: centre {centre:g} must lie between the locks left {left:g} and "
            f"right {right:g}; calibrate again"
        )
    return SteeringLocks(centre, left, right)


def _parse_gears(table: Mapping[str, Any], source: ByteField | DbcField, where: str):
    gears = table.get("gears")
    if gears is None:
        return DEFAULT_GEARS
    if not isinstance(gears, dict) or not gears:
        raise ConfigError(f'{where}: gears must be a table like {{ R = "reverse", N = "neutral" }}')
    choices: dict[str, float] = {}
    if isinstance(source, DbcField):
        signal = source.definition.get_signal_by_name(source.signal)
        choices = {str(name): float(value) for value, name in (signal.choices or {}).items()}
    modes: dict[float, str] = {}
    for key, mode in gears.items():
        if mode not in GEAR_MODES:
            raise ConfigError(
                f"{where}: gears.{key} = {mode!r} must be one of {', '.join(GEAR_MODES)}"
                f"{suggest(str(mode), GEAR_MODES)}"
            )
        if key in choices:
            modes[choices[key]] = mode
            continue
        try:
            modes[float(key)] = mode
        except ValueError:
            named = f"; the signal's choices: {', '.join(choices)}" if choices else ""
            raise ConfigError(
                f"{where}: gears key {key!r} is neither a raw value nor a choice name of the "
                f"signal{suggest(key, choices)}{named}"
            ) from None
    return MappingProxyType(modes)


def _parse_control(
    role: str,
    table: Any,
    databases: Mapping[str, tuple[Path, Any]],
    default_staleness_ms: float,
    where: str,
) -> Control:
    where = f"{where} [signals.{role}]"
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: must be a table")
    extra = {"steering": _STEERING_KEYS, "gear": _GEAR_KEYS}.get(role, ())
    for key in (*_STEERING_KEYS, *_GEAR_KEYS):
        if key in table and key not in extra:
            owner = "steering" if key in _STEERING_KEYS else "gear"
            raise ConfigError(f"{where}: {key} = ... belongs in [signals.{owner}]")
    source = _parse_source(table, databases, where, extra)
    staleness_ms = get_number(
        table, "staleness_ms", default_staleness_ms, where, low=1, high=60_000
    )
    return Control(
        role=role,
        source=source,
        staleness_s=staleness_ms / 1000.0,
        locks=_parse_locks(table, where) if role == "steering" else None,
        gears=_parse_gears(table, source, where) if role == "gear" else DEFAULT_GEARS,
    )


def parse_can_config(data: Mapping[str, Any], where: str, base_dir: Path) -> CanConfig:
    check_keys(data, _TOP_KEYS, where)
    if data.get("kind") != "can":
        raise ConfigError(f'{where}: kind must be "can", got {data.get("kind")!r}')
    staleness_ms = get_number(
        data, "staleness_ms", DEFAULT_STALENESS_S * 1000, where, low=1, high=60_000
    )
    finish_after_ms = data.get("finish_after_ms")
    if finish_after_ms is not None:
        finish_after_ms = get_number(data, "finish_after_ms", 0, where, low=1, high=3_600_000)
    raw_log = get_str(data, "raw_log", "blf", where)
    if raw_log not in RAW_LOG_FORMATS:
        raise ConfigError(f"{where}: raw_log must be one of {', '.join(RAW_LOG_FORMATS)}")
    dbc_table = data.get("dbc")
    databases = _parse_dbcs(dbc_table, where, base_dir) if dbc_table is not None else {}
    signals = data.get("signals", {})
    check_keys(signals, ROLES, f"{where} [signals]")
    missing = [role for role in REQUIRED_ROLES if role not in signals]
    if missing:
        raise ConfigError(f"{where}: map at least {', '.join(missing)} in [signals.<name>]")
    controls = {
        role: _parse_control(role, table, databases, staleness_ms, where)
        for role, table in signals.items()
    }
    return CanConfig(
        name=get_str(data, "name", "CAN bus", where) or "CAN bus",
        bus=_parse_bus(data.get("bus", {}), where),
        controls=MappingProxyType(controls),
        finish_after_s=finish_after_ms / 1000.0 if finish_after_ms is not None else None,
        dbc_paths=tuple(path for path, _ in databases.values()),
        databases=tuple(database for _, database in databases.values()),
        raw_log=str(raw_log),
    )


def load_can_config(path: Path | str) -> CanConfig:
    """Read and validate a CAN input file; the DBCs it names are resolved beside it."""
    path = Path(path)
    config = parse_can_config(load_toml(path), str(path), path.parent)
    return replace(config, path=path)


class SignalReader:
    """One DBC signal decoded on its own, its multiplexer condition checked here.

    Decoding only the mapped signal, alone, means its neighbours never matter: a
    non-strict DBC's overlapping or oversized signals (which cantools cannot decode
    as a whole message) and a multiplexed message's other pages. `read` gives None
    when the frame's multiplexer value does not carry the signal, and raises
    ValueError for a value the message does not define at all.
    """

    def __init__(self, message: Any, signal_name: str) -> None:
        import copy

        from cantools.database.can import Message

        signal = message.get_signal_by_name(signal_name)
        alone = copy.copy(signal)
        alone.multiplexer_ids, alone.multiplexer_signal, alone.is_multiplexer = None, None, False
        self.name = signal_name
        self.message = Message(
            frame_id=message.frame_id,
            name=message.name,
            length=message.length,
            signals=[alone],
            strict=False,
            is_extended_frame=message.is_extended_frame,
            is_fd=message.is_fd,
        )
        self.pages: frozenset[int] = frozenset(signal.multiplexer_ids or ())
        self.multiplexer: SignalReader | None = None
        self.known_pages: frozenset[int] = frozenset()
        if signal.multiplexer_signal is not None:
            self.multiplexer = SignalReader(message, signal.multiplexer_signal)
            self.known_pages = frozenset(
                page
                for other in message.signals
                if other.multiplexer_signal == signal.multiplexer_signal
                for page in other.multiplexer_ids or ()
            )

    def read(self, data: bytes) -> float | None:
        from cantools.database.errors import DecodeError

        if self.multiplexer is not None:
            page = self.multiplexer.read(data)
            if page is None:
                return None
            if page not in self.pages:
                if page not in self.known_pages:
                    known = ", ".join(str(p) for p in sorted(self.known_pages))
                    raise ValueError(
                        f"{self.message.name}: multiplexer {self.multiplexer.name} = {page:g} "
                        f"is none of the DBC's ({known})"
                    )
                return None  # another page of the message: this frame does not carry it
        try:
            # a plain message decodes to a mapping (containers, not read here, to a list)
            decoded = cast("Mapping[str, Any]", self.message.decode(data, decode_choices=False))
            value = decoded[self.name]
        except (DecodeError, ValueError, KeyError, IndexError) as error:
            raise ValueError(f"{self.message.name}: {error or type(error).__name__}") from None
        return float(value)


class FrameDecoder:
    """Frames -> signal values by role; unknown ids give None, bad frames raise ValueError.

    A multiplexed message carries some signals only under some multiplexer values: a
    frame without a control's signal just does not update that control.
    """

    def __init__(self, config: CanConfig) -> None:
        self.config = config
        self._by_id: dict[int, list[tuple[Control, SignalReader | None]]] = {}
        for control in config.controls.values():
            source = control.source
            reader = (
                SignalReader(source.definition, source.signal)
                if isinstance(source, DbcField)
                else None
            )
            self._by_id.setdefault(control.arbitration_id, []).append((control, reader))

    @property
    def mapped_ids(self) -> list[int]:
        return sorted(self._by_id)

    def decode(self, arbitration_id: int, data: bytes) -> dict[str, float] | None:
        """Signal values carried by this frame by role, or None when no control uses its id."""
        readers = self._by_id.get(arbitration_id)
        if readers is None:
            return None
        values: dict[str, float] = {}
        data = bytes(data)
        for control, reader in readers:
            source = control.source
            if reader is not None and isinstance(source, DbcField):
                physical = reader.read(data)
                if physical is None:
                    continue
                value = physical * source.scale + source.offset
            elif isinstance(source, ByteField):
                value = source.decode(data)
            if not math.isfinite(value):
                raise ValueError(f"{control.role} decoded to {value}")
            values[control.role] = value
        return values

    def control(self, values: Mapping[str, float]) -> ControlState:
        """The controls for the latest values: calibrated steering, the gear's mode applied."""
        throttle, brake = values.get("throttle", 0.0), values.get("brake", 0.0)
        steering = values.get("steering", 0.0)
        if "steering" in self.config.controls:
            steering = self.config.controls["steering"].value(steering)
        mode = self.gear_mode(values)
        if mode in ("neutral", "park"):
            throttle = 0.0  # not in gear: the engine does not drive the wheels
        if mode == "park":
            brake = 1.0
        return ControlState(
            steering=steering,
            throttle=throttle,
            brake=brake,
            gear=REVERSE if mode == "reverse" else FORWARD,
        )

    def gear_mode(self, values: Mapping[str, float]) -> str:
        gear = self.config.controls.get("gear")
        if gear is None or "gear" not in values:
            return "forward"
        return gear.gears.get(values["gear"], "forward")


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
    errors_by_id: Mapping[int, int] = field(default_factory=dict)
    """Undecodable frames per arbitration id (-1: error frames)."""
    ages_ms: Mapping[str, float | None] = field(default_factory=dict)
    """Per control: milliseconds since its last value (None: never had one)."""
    stale_roles: tuple[str, ...] = ()
    gear_mode: str = "forward"

    def to_raw(self) -> dict[str, Any]:
        raw = {
            "can": dict(self.values),
            "stale": self.stale,
            "bus_timestamp": self.bus_timestamp,
            "host_monotonic_ns": self.host_ns,
            "frames": self.frames,
            "undecodable": self.undecodable,
        }
        if "gear" in self.values:
            raw["gear_mode"] = self.gear_mode
        return raw


def _ids_text(counts: Mapping[int, int], limit: int = 4) -> str:
    """'0x100 x3, 0x101 x1' for the ids with the most errors."""
    ranked = sorted(counts.items(), key=lambda item: -item[1])
    parts = [("error frames" if i < 0 else f"{i:#05x}") + f" x{n}" for i, n in ranked[:limit]]
    if len(ranked) > limit:
        parts.append(f"{len(ranked) - limit} more ids")
    return ", ".join(parts)


class CanReceiver:
    """A python-can listener: decodes in the Notifier's thread, hands out snapshots.

    It never raises into the Notifier (whose thread would end): every failure on a
    frame is counted for its id. `log_to(writer)` also passes every frame to a
    python-can writer (the raw log of a take), under the same lock.
    """

    def __init__(self, config: CanConfig, clock_ns=time.monotonic_ns) -> None:
        self.config = config
        self.decoder = FrameDecoder(config)
        self._clock_ns = clock_ns
        self._lock = threading.Lock()
        self._values: dict[str, float] = {}
        self._seen_ns: dict[str, int] = {}
        self._bus_timestamp: float | None = None
        self.frames = self.decoded = self.undecodable = self.ignored = 0
        self.errors_by_id: dict[int, int] = {}
        self.other_ids: dict[int, int] = {}
        """Frames per id that no control maps (the first 64 ids seen), for diagnosis."""
        self.last_error = ""
        self.started_ns = clock_ns()
        self._writer: Any = None
        self.log_error = ""

    def __call__(self, message: Any) -> None:
        """Listener entry point (python-can accepts a callable)."""
        self.on_message(
            message.arbitration_id,
            message.data,
            message.timestamp,
            message.is_error_frame,
            message=message,
        )

    def log_to(self, writer: Any) -> Any:
        """Pass every frame to `writer` from now on (None: stop); returns the previous one."""
        with self._lock:
            previous, self._writer = self._writer, writer
            return previous

    def on_message(
        self,
        arbitration_id: int,
        data: bytes,
        bus_timestamp: float,
        is_error_frame: bool = False,
        *,
        message: Any = None,
    ) -> None:
        host_ns = self._clock_ns()
        with self._lock:
            self.frames += 1
            if self._writer is not None and message is not None:
                self._log(message)
            if is_error_frame:
                self._count_error(-1, "error frame")
                return
            try:
                values = self.decoder.decode(arbitration_id, data)
            except Exception as error:  # one bad frame must never end the Notifier's thread
                self._count_error(arbitration_id, f"id {arbitration_id:#x}: {error}")
                return
            if values is None:
                self.ignored += 1
                if arbitration_id in self.other_ids or len(self.other_ids) < 64:
                    self.other_ids[arbitration_id] = self.other_ids.get(arbitration_id, 0) + 1
                return
            self.decoded += 1
            self._values.update(values)
            for role in values:
                self._seen_ns[role] = host_ns
            self._bus_timestamp = bus_timestamp

    def _count_error(self, key: int, text: str) -> None:
        self.undecodable += 1
        self.errors_by_id[key] = self.errors_by_id.get(key, 0) + 1
        self.last_error = text

    def _log(self, message: Any) -> None:
        try:
            self._writer.on_message_received(message)
        except Exception as error:  # a full disk stops the raw log, never the controls
            self.log_error = f"the raw CAN log stopped: {error}"
            self._writer = None

    def snapshot(self) -> CanSnapshot:
        now = self._clock_ns()
        controls = self.config.controls
        with self._lock:
            watched = [role for role in controls if role != "gear"]
            ages = {
                role: (now - self._seen_ns[role]) / 1e6 if role in self._seen_ns else None
                for role in controls
            }
            late = [
                role
                for role in watched
                if now - self._seen_ns.get(role, self.started_ns) > controls[role].staleness_s * 1e9
                and role in self._seen_ns
            ]
            never = [role for role in watched if role not in self._seen_ns]
            values = dict(self._values)
            stale = bool(late) or bool(never)
            warning = ""
            if late:
                warning = (
                    f"CAN {self.config.channel}: "
                    + ", ".join(
                        f"no {role} frame for {ages[role]:.0f} ms "
                        f"(timeout {controls[role].staleness_s * 1000:.0f} ms)"
                        for role in late
                    )
                    + ": controls neutral"
                )
            elif never:
                warning = f"CAN {self.config.channel}: waiting for {', '.join(never)} frames"
            if self.undecodable:
                warning = (warning + "; " if warning else "") + (
                    f"{self.undecodable} undecodable frame(s) ({_ids_text(self.errors_by_id)}), "
                    f"last: {self.last_error}"
                )
            if self.log_error:
                warning = (warning + "; " if warning else "") + self.log_error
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
                errors_by_id=dict(self.errors_by_id),
                ages_ms=ages,
                stale_roles=tuple(late + never),
                gear_mode=self.decoder.gear_mode(values),
            )

    def dead_input(self, after_s: float | None = None) -> str:
        """Why no control has had a value `after_s` (DEAD_INPUT_S) after opening, or ""."""
        after_s = DEAD_INPUT_S if after_s is None else after_s
        with self._lock:
            if self.decoded or self._clock_ns() - self.started_ns < after_s * 1e9:
                return ""
            frames, errors, others = self.frames, dict(self.errors_by_id), dict(self.other_ids)
        bus, where = self.config.bus, self.config.bus.describe()
        mapped = ", ".join(f"{i:#05x}" for i in self.decoder.mapped_ids)
        if frames == 0:
            hint = "check that the bus is up and the interface and channel are right"
            if not bus.crosses_processes:
                hint = (
                    f"python-can's {bus.interface!r} interface reaches only buses in this "
                    'process: to receive from another program use interface = "udp_multicast" '
                    "(or a real bus), or play a log here with --replay LOG"
                )
            return f"CAN {where}: no frames in {after_s:g} s; {hint}"
        if errors:
            return (
                f"CAN {where}: {frames} frames in {after_s:g} s but none decodes "
                f"({_ids_text(errors)}); is the DBC or byte map the vehicle's?"
            )
        seen = _ids_text(others, limit=6).replace(" x", " ×")
        return (
            f"CAN {where}: {frames} frames in {after_s:g} s but none with a mapped id "
            f"(mapped: {mapped}; seen: {seen}); wrong input file or bus?"
        )


def _driver_hint(interface: str, error: Exception) -> str | None:
    """What to install or set when `error` says the interface's driver or options are missing."""
    import can

    text = str(error).lower()
    missing = isinstance(
        error, ImportError | NameError | can.CanInterfaceNotImplementedError | TypeError
    ) or any(word in text for word in ("library", "not found", "not installed", "dll", "module"))
    if not missing:
        return None
    needs = INTERFACE_DRIVERS.get(interface)
    if isinstance(error, TypeError):
        arguments = re.findall(r"'(\w+)'", str(error))
        given = f" ({', '.join(arguments)})" if arguments else ""
        return f"it needs more options{given}: add them to [bus]" + (
            f"; it needs {needs}" if needs else ""
        )
    return f"install {needs}" if needs else None


def open_bus(
    options: BusOptions,
    *,
    fix: str = "check the [bus] section of the CAN input file",
) -> Any:
    """A python-can bus; failures become one DeviceError line naming the interface and `fix`
    (what to install when the interface's driver is missing)."""
    import can

    kwargs = options.kwargs()
    name, channel = options.interface, options.channel
    if name not in can.VALID_INTERFACES:
        raise DeviceError(
            f"unknown CAN interface {name!r}{suggest(name, sorted(can.VALID_INTERFACES))}; "
            f"python-can has {', '.join(sorted(can.VALID_INTERFACES))}; {fix}"
        )
    try:
        return can.Bus(**kwargs)
    except Exception as error:  # drivers raise anything: OSError, NameError, TypeError, ...
        hint = _driver_hint(name, error)
        if hint is not None:
            raise DeviceError(
                f"CAN interface {name!r} is not usable here: {hint} (python-can said: "
                f"{str(error).splitlines()[0] if str(error) else type(error).__name__})"
            ) from None
        raise DeviceError(
            f"cannot open CAN interface {name!r} channel {channel!r}: {error}; {fix}"
        ) from None


def _widen_receive_queue(bus: Any) -> None:
    """A udp_multicast bus's socket gets UDP_RECEIVE_BUFFER_BYTES (python-can has no option)."""
    import socket

    sock = getattr(getattr(bus, "_multicast", None), "_socket", None)
    if isinstance(sock, socket.socket):
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, UDP_RECEIVE_BUFFER_BYTES)


def raw_log_writer(path: Path) -> Any:
    """A python-can writer for the raw frames of a take (.blf or .asc by the suffix)."""
    import can

    try:
        return can.Logger(str(path))
    except (OSError, ValueError) as error:
        raise DeviceError(f"cannot write the raw CAN log {path}: {error}") from None


class CanInput:
    """A bus, a Notifier thread and a CanReceiver; `snapshot()` never blocks on the bus."""

    def __init__(self, config: CanConfig, bus: Any = None, clock_ns=time.monotonic_ns) -> None:
        import can

        self.config = config
        self.receiver = CanReceiver(config, clock_ns)
        self.bus = bus if bus is not None else open_bus(config.bus)
        self._owns_bus = bus is None
        _widen_receive_queue(self.bus)
        self.notifier = can.Notifier(self.bus, [self.receiver], timeout=0.05)
        self._raw_path: Path | None = None
        self._closed = False

    def snapshot(self) -> CanSnapshot:
        return self.receiver.snapshot()

    def log_raw(self, path: Path | None) -> None:
        """Log every frame to `path` from now on (None: stop and finish the current log)."""
        writer = raw_log_writer(path) if path is not None else None
        previous = self.receiver.log_to(writer)
        if previous is not None:
            previous.stop()
        self._raw_path = path

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self.notifier.stop()
        self.log_raw(None)
        if self._owns_bus:
            self.bus.shutdown()

    def __enter__(self) -> CanInput:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def set_table_values(path: Path, table: str, values: Mapping[str, float]) -> None:
    """Set `key = number` lines in `[table]` of a TOML file, keeping every other line and
    comment; written atomically (a crash never leaves half a file)."""
    lines = path.read_text(encoding="utf-8").splitlines()
    header = re.compile(r"^\s*\[\s*" + re.escape(table) + r"\s*\]\s*(#.*)?$")
    start = next((i for i, line in enumerate(lines) if header.match(line)), None)
    if start is None:
        raise ConfigError(f"{path}: no [{table}] table to save the calibration in")
    end = next(
        (i for i in range(start + 1, len(lines)) if lines[i].lstrip().startswith("[")), len(lines)
    )
    while end > start + 1 and not lines[end - 1].strip():
        end -= 1
    for key, number in values.items():
        text = f"{key} = {number:.6g}"
        pattern = re.compile(r"^\s*" + re.escape(key) + r"\s*=")
        at = next((i for i in range(start + 1, end) if pattern.match(lines[i])), None)
        if at is None:
            lines.insert(end, text)
            end += 1
        else:
            comment = lines[at].partition("#")[2]
            lines[at] = f"{text}  # {comment.strip()}" if comment.strip() else text
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_text("\n".join(lines) + "\n", encoding="utf-8")
    os.replace(temporary, path)
