"""Progress reporting for long work (scoring, learning, training), one convention for all.

A long job takes an optional `progress` callable and calls it as
`progress(done, total, message)`; returning False asks the job to stop, and the
job then raises `peg_studio.errors.Cancelled`. The CLI's progress bar and the
studio's progress bar are two such callables around the same code.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO

from peg_studio.errors import Cancelled

ProgressCallback = Callable[[int, int, str], bool | None]


def report(progress: ProgressCallback | None, done: int, total: int, message: str = "") -> None:
    """Call `progress` if given; raise `Cancelled` when it returns False."""
    if progress is not None and progress(done, total, message) is False:
        raise Cancelled(f"cancelled at {done}/{total}: {message}".rstrip(": "))


class TerminalProgress:
    """A one-line progress bar on a terminal; silent when the stream is not a TTY."""

    def __init__(self, stream: TextIO | None = None, min_interval_s: float = 0.1) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self.min_interval_s = min_interval_s
        self._last = 0.0

    def __call__(self, done: int, total: int, message: str = "") -> bool:
        now = time.monotonic()
        if self.enabled and (done >= total or now - self._last >= self.min_interval_s):
            self._last = now
            width = 30
            filled = width * done // total if total else width
            bar = "#" * filled + "-" * (width - filled)
            self.stream.write(f"\r[{bar}] {done}/{total} {message[:40]:<40}")
            if done >= total:
                self.stream.write("\n")
            self.stream.flush()
        return True


class PhaseProgress:
    """One phase of a longer job: maps the phase's `progress(done, total)` onto
    [start, end] of the whole job (reported per mille), its message prefixed by `label`."""

    def __init__(
        self, progress: ProgressCallback | None, start: float, end: float, label: str
    ) -> None:
        self.progress, self.start, self.end, self.label = progress, start, end, label

    def __call__(self, done: int, total: int, message: str = "") -> bool | None:
        if self.progress is None:
            return True
        fraction = self.start + (self.end - self.start) * (done / total if total else 1.0)
        return self.progress(
            round(1000 * fraction), 1000, f"{self.label}: {message}" if message else self.label
        )
