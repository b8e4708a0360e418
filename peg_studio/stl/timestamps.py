"""Signals with time stamps onto the uniform grid the engine evaluates on (sample-and-hold).

Robot logs are sampled unevenly. The engine's semantics are discrete time on a uniform
grid (rtamt's), so time-stamped samples are first resampled: the grid runs from the first
stamp in steps of `dt` until it covers the last one, and each grid point holds the latest
sample at or before it (zero-order hold: a value stays until the next one is measured).
`dt` defaults to the smallest gap between stamps and may not exceed it, so no sample is
ever skipped; on evenly stamped data the grid is the stamps themselves and nothing changes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from peg_studio.errors import SpecError

_TOLERANCE = 1e-9
"""Relative to dt: stamps this close to a grid point count as on it (decimal stamps such as
0.30000000000000004)."""


def resample_hold(
    times: object, signals: Mapping[str, object], dt: float | None = None
) -> tuple[np.ndarray, dict[str, np.ndarray], float | None]:
    """(grid times, signals on the grid, dt): `signals` measured at `times` (seconds,
    strictly increasing) held onto the uniform grid described in the module doc.

    >>> grid, held, dt = resample_hold([0.0, 0.1, 0.3], {"x": [1.0, 2.0, 3.0]})
    >>> grid.round(9).tolist(), held["x"].tolist(), dt
    ([0.0, 0.1, 0.2, 0.3], [1.0, 2.0, 2.0, 3.0], 0.1)
    """
    stamps = np.asarray(times, dtype=np.float64)
    if stamps.ndim != 1 or stamps.size == 0:
        raise SpecError("time stamps must be a non-empty 1-D sequence of seconds")
    if not np.isfinite(stamps).all():
        bad = int(np.flatnonzero(~np.isfinite(stamps))[0])
        raise SpecError(f"time stamp {bad} is {stamps[bad]}: every stamp must be a finite time")
    gaps = np.diff(stamps)
    if (gaps <= 0).any():
        bad = int(np.flatnonzero(gaps <= 0)[0]) + 1
        raise SpecError(
            f"time stamp {bad} ({stamps[bad]:g} s) is not after the one before it "
            f"({stamps[bad - 1]:g} s): stamps must increase strictly (sort the samples, "
            "drop repeated ones)"
        )
    arrays = {str(name): np.asarray(values, dtype=np.float64) for name, values in signals.items()}
    for name, array in arrays.items():
        if array.shape != stamps.shape:
            raise SpecError(
                f"signal {name!r} has {array.size} values for {stamps.size} time stamps"
            )
    if gaps.size == 0:
        return stamps.copy(), arrays, dt
    smallest = float(gaps.min())
    if dt is None:
        dt = smallest
    elif not (math.isfinite(dt) and dt > 0):
        raise SpecError(f"sampling period dt must be a positive number of seconds, got {dt!r}")
    elif dt > smallest * (1 + _TOLERANCE):
        at = int(np.argmin(gaps)) + 1
        raise SpecError(
            f"time stamps {at - 1} and {at} are {smallest:g} s apart: a grid of dt={dt:g} s "
            f"would skip samples; give a dt of at most {smallest:g} s"
        )
    steps = math.ceil((stamps[-1] - stamps[0]) / dt - _TOLERANCE)
    grid = stamps[0] + dt * np.arange(steps + 1)
    held = np.searchsorted(stamps, grid + _TOLERANCE * dt, side="right") - 1
    return grid, {name: array[held] for name, array in arrays.items()}, dt
