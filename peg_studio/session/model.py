"""The immutable, validated `Session` (one demonstration) and its builder (writer and reader)."""

from __future__ import annotations

import json
from array import array
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from types import MappingProxyType
from typing import Any, NamedTuple

import numpy as np

from peg_studio.errors import SessionFormatError

_LEAVES = frozenset({str, int, float, bool, type(None)})
_COMPACT_JSON = json.JSONEncoder(separators=(",", ":"))
"""One encoder for every step's raw values (`json.dumps` with options builds one per call)."""


def freeze(value: Any) -> Any:
    """A deep read-only copy of decoded JSON: objects become mappings, arrays tuples.

    Numbers and strings are kept without a call each: a header holds dozens, and
    freezing it is a sizeable part of reading a short session from its cache.
    """
    if isinstance(value, dict):
        return MappingProxyType(
            {key: item if type(item) in _LEAVES else freeze(item) for key, item in value.items()}
        )
    if isinstance(value, list | tuple):
        return tuple([item if type(item) in _LEAVES else freeze(item) for item in value])
    return value


def thaw(value: Any) -> Any:
    """The inverse of `freeze`: plain dicts and lists, ready for `json.dumps`."""
    if isinstance(value, Mapping):
        return {key: thaw(item) for key, item in value.items()}
    if isinstance(value, tuple | list):
        return [thaw(item) for item in value]
    return value


def _read_only(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


class Pause(NamedTuple):
    """A pause before step `step` (1-based), host time `paused_at` to `resumed_at` (None: never)."""

    step: int
    paused_at: float
    resumed_at: float | None


@dataclass(frozen=True, eq=False)
class Session:
    """One recorded demonstration, read back and validated.

    With N steps: `observations`, `sim_time`, `host_time` and every signal have
    N + 1 samples (sample 0 is the state after reset); `actions`, `rewards` and
    `raw` have N. Arrays are read-only.

    Attributes:
        path: the session file.
        header_record: the file's header record as decoded, upgraded to the current version
            (not to be changed; `header` is its read-only copy).
        format_version: the version the file was written in (before upgrading).
        observations: shape (N + 1, *observation_space.shape).
        actions: shape (N, *action_space.shape), the normalized env actions.
        rewards: shape (N,), the env's own rewards.
        signals: STL signal name -> float64 array of shape (N + 1,).
        sim_time: simulated seconds (or steps in turn-based worlds) of each sample.
        host_time: host `time.monotonic()` seconds of each sample.
        pauses: every pause of the recording, in order.
        outcome: one of `format.OUTCOMES` ("recovered" when the footer is missing).
        truncated: the file ended without a footer (the recorder stopped or was killed);
            every committed step was read.
        duration_s: host seconds from start to close; None when truncated.
        episode_over: whether the episode had ended (goal, hard failure, time limit) when
            the take was closed; None when the file does not say (written before it was
            recorded, or recovered).
        clock_jump_s: how far the wall clock was moved during the take (seconds, the
            footer's ``clock_jump_s``), or None when it was not.
    """

    path: Path
    header_record: Mapping[str, Any]
    format_version: int
    observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    signals: Mapping[str, np.ndarray]
    sim_time: np.ndarray
    host_time: np.ndarray
    pauses: tuple[Pause, ...]
    outcome: str
    truncated: bool
    duration_s: float | None
    episode_over: bool | None
    raw_source: tuple[Mapping[str, Any], ...] | memoryview = field(repr=False)
    clock_jump_s: float | None = None
    """The raw values, or their JSON text when read from the cache (decoded on first use)."""

    @cached_property
    def header(self) -> Mapping[str, Any]:
        """The header record, read-only (frozen on first use: scoring reads only a few of its
        fields, and freezing it cost a twentieth of scoring a short cached session)."""
        header: Mapping[str, Any] = self._frozen(self.header_record)
        return header

    @cached_property
    def recorded_map(self) -> Any:
        """The header's map, read-only (a grid's rows are a tuple of strings)."""
        return self._frozen(self.header_record["map"])

    def _frozen(self, value: Any) -> Any:
        """`freeze(value)`; a header nested too deeply for it (only a crafted cache can hold
        one: the text's header is checked) is this file's error."""
        try:
            return freeze(value)
        except RecursionError:
            raise SessionFormatError(
                self.path, "the header nests too deeply: not a session (delete its cache)"
            ) from None

    @property
    def env_id(self) -> str | None:
        """The env the session was recorded in, as its header names it."""
        env = self.header_record.get("env")
        return env.get("id") if isinstance(env, Mapping) else None

    @cached_property
    def raw(self) -> tuple[Mapping[str, Any], ...]:
        """The input device's raw values of each step (read-only mappings)."""
        if isinstance(self.raw_source, memoryview):
            raw: tuple[Mapping[str, Any], ...] = freeze(json.loads(bytes(self.raw_source)))
            return raw
        return self.raw_source

    @property
    def steps(self) -> int:
        return len(self.actions)

    @property
    def incomplete(self) -> bool:
        """Stopped before its episode ended: the person (or the input) gave up half-way, so
        its score does not say how well the task was done. Learning leaves it out unless asked."""
        return self.outcome == "stopped" and self.episode_over is False

    def left_out_because(
        self, *, include_discarded: bool = False, include_incomplete: bool = False
    ) -> str | None:
        """Why scoring, learning and training leave this session out unless asked to include
        it ("discarded", "incomplete: ..."), or None when it counts as a demonstration."""
        if self.outcome == "discarded" and not include_discarded:
            return "discarded"
        if self.incomplete and not include_incomplete:
            return "incomplete: stopped before the episode ended"
        return None

    @property
    def task_name(self) -> str:
        name: str = self.header_record["task"]["name"]
        return name

    @property
    def params(self) -> Mapping[str, float]:
        """The env's map-dependent constants (STL params such as T_goal) as the header records
        them; scoring recomputes them from the task and the map, and `check` compares."""
        params: Mapping[str, float] = self.header["params"]
        return params

    @property
    def operator(self) -> str:
        operator: str = self.header_record["operator"]
        return operator

    @property
    def input_device(self) -> str:
        device: str = self.header_record["input_device"]
        return device

    @property
    def seed(self) -> int | None:
        seed: int | None = self.header_record["seed"]
        return seed

    @property
    def dt(self) -> float | None:
        dt: float | None = self.header_record["dt"]
        return dt


class _Column:
    """A growing column of fixed-shape numbers: a flat `array.array` (8 bytes a number).

    `array.array` over-allocates geometrically, so appending is amortized O(1)
    and the spare capacity stays a few percent; nothing per step is a Python object.
    """

    def __init__(self, dtype: str, shape: tuple[int, ...] = ()) -> None:
        self.dtype = np.int64 if dtype == "int64" else np.float64
        self.shape = tuple(shape)
        self.values = array("q" if self.dtype is np.int64 else "d")
        self.count = 0

    def append(self, value: Any) -> None:
        """Add one row: a number, or nested lists of `shape` (checked by the caller)."""
        if self.shape:
            _flatten_into(self.values, value, len(self.shape))
        else:  # most columns: a call less per number read
            self.values.append(value)
        self.count += 1

    def to_numpy(self) -> np.ndarray:
        """A copy, shape (count, *shape)."""
        return np.array(self.values, dtype=self.dtype).reshape((self.count, *self.shape))

    def hand_over(self) -> np.ndarray:
        """The values as an array without a copy (a long take's columns are not held twice);
        the column takes no more rows after it (`array.array` refuses to grow under a view)."""
        return np.frombuffer(self.values, dtype=self.dtype).reshape((self.count, *self.shape))

    def __len__(self) -> int:
        return self.count


def _flatten_into(values: array[Any], item: Any, ndim: int) -> None:
    if ndim == 0:
        values.append(item)
    elif ndim == 1:
        values.extend(item)
    else:
        for part in item:
            _flatten_into(values, part, ndim - 1)


class SessionBuilder:
    """Accumulates samples by column and makes the `Session`; writer and reader share it.

    Every column is a flat array of numbers (8 bytes a number, no Python
    object per step), so a recording holds a few hundred bytes per step: the
    car's is about 250, an hour at 10 Hz under 10 MB. The raw device values
    are kept as they come (decoded JSON) or, with `raw_as_json` (the writer),
    as one growing JSON text that the `Session` decodes on first use, as a
    cached session does.
    """

    def __init__(
        self, header: dict[str, Any], format_version: int, *, raw_as_json: bool = False
    ) -> None:
        self.header = header
        self.format_version = format_version
        self.signal_names: list[str] = list(header["signal_names"])
        obs_space, action_space = header["observation_space"], header["action_space"]
        self.observations = _Column(obs_space["dtype"], obs_space["shape"])
        self.actions = _Column(action_space["dtype"], action_space["shape"])
        self.rewards = _Column("float64")
        self._raw_json: bytearray | None = bytearray(b"[") if raw_as_json else None
        self.raw: list[dict[str, Any]] = []
        self.sim_time = _Column("float64")
        self.host_time = _Column("float64")
        self.signal_columns: dict[str, _Column] = {
            name: _Column("float64") for name in self.signal_names
        }
        self.pauses: list[Pause] = []

    @property
    def steps(self) -> int:
        return len(self.actions)

    @property
    def paused(self) -> bool:
        return bool(self.pauses) and self.pauses[-1].resumed_at is None

    def signal(self, name: str) -> np.ndarray:
        """The samples of one signal so far (a copy)."""
        return self.signal_columns[name].to_numpy()

    def add_sample(
        self, sim_time: float, host_time: float, observation: Any, signals: Mapping[str, float]
    ) -> None:
        self.sim_time.append(sim_time)
        self.host_time.append(host_time)
        self.observations.append(observation)
        for name in self.signal_names:
            self.signal_columns[name].append(signals[name])

    def add_step(
        self,
        sim_time: float,
        host_time: float,
        action: Any,
        raw: dict[str, Any],
        reward: float,
        observation: Any,
        signals: Mapping[str, float],
    ) -> None:
        self.actions.append(action)
        if self._raw_json is None:
            self.raw.append(raw)
        else:
            if self.steps > 1:
                self._raw_json += b","
            self._raw_json += _COMPACT_JSON.encode(raw).encode()
        self.rewards.append(reward)
        self.add_sample(sim_time, host_time, observation, signals)

    def add_step_record(self, record: Mapping[str, Any]) -> None:
        """Add a step record as it stands in the file (already checked)."""
        self.add_step(
            record["sim_time"],
            record["host_time"],
            record["action"],
            record["raw"],
            record["reward"],
            record["obs"],
            record["signals"],
        )

    def pause(self, host_time: float) -> None:
        self.pauses.append(Pause(self.steps + 1, host_time, None))

    def resume(self, host_time: float) -> None:
        self.pauses[-1] = self.pauses[-1]._replace(resumed_at=host_time)

    def build(
        self,
        path: Path,
        *,
        outcome: str,
        truncated: bool,
        duration_s: float | None,
        episode_over: bool | None = None,
        clock_jump_s: float | None = None,
    ) -> Session:
        """The finished `Session`; it takes the builder's columns over, so nothing is added
        after this."""
        if self._raw_json is None:
            raw_source: tuple[Mapping[str, Any], ...] | memoryview = freeze(self.raw)
        else:
            self._raw_json += b"]"
            raw_source = memoryview(self._raw_json).toreadonly()
        return Session(
            path=Path(path),
            header_record=self.header,
            format_version=self.format_version,
            observations=_read_only(self.observations.hand_over()),
            actions=_read_only(self.actions.hand_over()),
            rewards=_read_only(self.rewards.hand_over()),
            signals=MappingProxyType(
                {
                    name: _read_only(column.hand_over())
                    for name, column in self.signal_columns.items()
                }
            ),
            sim_time=_read_only(self.sim_time.hand_over()),
            host_time=_read_only(self.host_time.hand_over()),
            pauses=tuple(self.pauses),
            outcome=outcome,
            truncated=truncated,
            duration_s=duration_s,
            episode_over=episode_over,
            raw_source=raw_source,
            clock_jump_s=clock_jump_s,
        )
