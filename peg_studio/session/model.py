"""The immutable, validated `Session` (one demonstration) and its builder (writer and reader)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from types import MappingProxyType
from typing import Any, NamedTuple

import numpy as np


def freeze(value: Any) -> Any:
    """A deep read-only copy of decoded JSON: objects become mappings, arrays tuples."""
    if isinstance(value, dict):
        return MappingProxyType({key: freeze(item) for key, item in value.items()})
    if isinstance(value, list | tuple):
        return tuple(freeze(item) for item in value)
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
        header: the file's header record (read-only mapping), upgraded to the current version.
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
    """

    path: Path
    header: Mapping[str, Any]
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
    raw_source: tuple[Mapping[str, Any], ...] | memoryview = field(repr=False)
    """The raw values, or their JSON text when read from the cache (decoded on first use)."""

    @cached_property
    def raw(self) -> tuple[Mapping[str, Any], ...]:
        """The input device's raw values of each step (read-only mappings)."""
        if isinstance(self.raw_source, memoryview):
            return freeze(json.loads(bytes(self.raw_source)))
        return self.raw_source

    @property
    def steps(self) -> int:
        return len(self.actions)

    @property
    def task_name(self) -> str:
        return self.header["task"]["name"]

    @property
    def params(self) -> Mapping[str, float]:
        """The env's map-dependent constants (STL params such as T_goal), recorded at reset."""
        return self.header["params"]

    @property
    def operator(self) -> str:
        return self.header["operator"]

    @property
    def input_device(self) -> str:
        return self.header["input_device"]

    @property
    def seed(self) -> int | None:
        return self.header["seed"]

    @property
    def dt(self) -> float | None:
        return self.header["dt"]


class SessionBuilder:
    """Accumulates samples by column and makes the `Session`; writer and reader share it."""

    def __init__(self, header: dict[str, Any], format_version: int) -> None:
        self.header = header
        self.format_version = format_version
        self.signal_names: list[str] = list(header["signal_names"])
        self.observations: list[Any] = []
        self.actions: list[Any] = []
        self.rewards: list[float] = []
        self.raw: list[dict[str, Any]] = []
        self.sim_time: list[float] = []
        self.host_time: list[float] = []
        self.signal_columns: dict[str, list[float]] = {name: [] for name in self.signal_names}
        self.pauses: list[Pause] = []

    @property
    def steps(self) -> int:
        return len(self.actions)

    @property
    def paused(self) -> bool:
        return bool(self.pauses) and self.pauses[-1].resumed_at is None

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
        self.raw.append(raw)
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
        self, path: Path, *, outcome: str, truncated: bool, duration_s: float | None
    ) -> Session:
        def column(values: list[Any], space: Mapping[str, Any], count: int) -> np.ndarray:
            dtype = np.int64 if space["dtype"] == "int64" else np.float64
            array = np.array(values, dtype=dtype)
            return _read_only(array.reshape((count, *space["shape"])))

        count = len(self.observations)
        return Session(
            path=Path(path),
            header=freeze(self.header),
            format_version=self.format_version,
            observations=column(self.observations, self.header["observation_space"], count),
            actions=column(self.actions, self.header["action_space"], self.steps),
            rewards=_read_only(np.array(self.rewards, dtype=np.float64)),
            signals=MappingProxyType(
                {
                    name: _read_only(np.array(values, dtype=np.float64))
                    for name, values in self.signal_columns.items()
                }
            ),
            sim_time=_read_only(np.array(self.sim_time, dtype=np.float64)),
            host_time=_read_only(np.array(self.host_time, dtype=np.float64)),
            pauses=tuple(self.pauses),
            outcome=outcome,
            truncated=truncated,
            duration_s=duration_s,
            raw_source=freeze(self.raw),
        )
