"""Recorded CAN logs played back with their timing: `can-replay` and `record --replay LOG`.

Real logs are not tidy: files joined together go back in time, a logger that
restarted jumps ahead by hours. `paced` sends each frame its logged gap after
the one before, measured from the previous frame (not from the first), so a
timestamp going backwards is re-based (sent right after the frame before) and a
gap longer than `skip_s` is shortened to `skip_s`, each with a warning, and never
turns into a burst of frames. `LogPlayer` plays a log onto a bus of this
process from a thread, for a recording driven by a log.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

from peg_studio.errors import ConfigError, DeviceError

MAX_WARNINGS = 3
"""Re-based timestamps reported one by one; the rest are counted."""
DEFAULT_SKIP_S = 5.0
"""The longest pause kept from a log; a longer gap is a jump in its clock."""
CATCH_UP_S = 0.1
"""A sender this far behind its schedule starts a new one instead of catching up in a burst."""


def open_log(path: Path) -> Any:
    """A python-can LogReader for `path`; a missing or unknown file is one ConfigError line."""
    import can

    if not path.is_file():
        raise ConfigError(f"{path}: log file not found")
    try:
        return can.LogReader(str(path))
    except (ValueError, OSError) as error:
        raise ConfigError(f"{path}: not a CAN log python-can can read: {error}") from None


class Pacing:
    """How a log's timestamps were re-based: counts, and the warnings worth showing."""

    def __init__(self, name: str, warn: Callable[[str], None]) -> None:
        self.name = name
        self.warn = warn
        self.backwards = self.jumps = 0

    def rebased(self, kind: str, index: int, gap: float, kept: float) -> None:
        if kind == "back":
            self.backwards += 1
        else:
            self.jumps += 1
        count = self.backwards + self.jumps
        if count <= MAX_WARNINGS:
            what = f"goes back {-gap:.3f} s" if kind == "back" else f"jumps ahead {gap:.1f} s"
            self.warn(
                f"{self.name}: the timestamp {what} at frame {index + 1}; re-based: sent "
                f"{kept:g} s after the frame before"
            )

    def summary(self) -> str:
        """One line for the end of a replay, "" when the log's time ran forward and smoothly."""
        if not (self.backwards or self.jumps):
            return ""
        return (
            f"{self.name}: re-based {self.backwards} backward and {self.jumps} forward "
            "timestamp jump(s)"
        )


def paced(
    messages: Iterable[Any],
    pacing: Pacing,
    *,
    skip_s: float,
    timing: bool = True,
    stop: threading.Event | None = None,
    clock: Callable[[], float] = time.perf_counter,
    sleep: Callable[[float], None] = time.sleep,
) -> Iterator[Any]:
    """Yield `messages` (error frames dropped) when each is due; see the module doc.

    A sender that fell behind catches up on its own schedule, but a re-based gap
    moves the schedule with it, so no jump in the log becomes a burst.
    """
    due = clock()
    previous: float | None = None
    for index, message in enumerate(messages):
        if stop is not None and stop.is_set():
            return
        if message.is_error_frame:
            continue
        if timing and previous is not None:
            gap = message.timestamp - previous
            if gap < 0:
                pacing.rebased("back", index, gap, 0.0)
                gap = 0.0
            elif gap > skip_s:
                pacing.rebased("jump", index, gap, skip_s)
                gap = skip_s
            due = max(due + gap, clock() - CATCH_UP_S)
            wait = due - clock()
            if wait > 1e-4:
                if stop is not None:
                    if stop.wait(wait):
                        return
                else:
                    sleep(wait)
        previous = message.timestamp
        yield message


class Sender:
    """Sends messages on a bus (without their logged channel), counting them as it goes."""

    def __init__(self, bus: Any) -> None:
        self.bus = bus
        self.sent = 0

    def send_all(self, messages: Iterable[Any]) -> None:
        import can

        for message in messages:
            message.channel = None
            try:
                self.bus.send(message)
            except can.CanError as error:
                raise DeviceError(f"sending frame {self.sent + 1} failed: {error}") from None
            self.sent += 1


class LogPlayer(threading.Thread):
    """Plays a log onto a bus of this process (python-can `virtual`), once, with its timing.

    `finished` is set when the log is done (or failed: `error` says why);
    warnings about the log's timestamps go to `warnings`.
    """

    def __init__(self, path: Path, channel: str, *, skip_s: float = DEFAULT_SKIP_S) -> None:
        super().__init__(name=f"replay {path.name}", daemon=True)
        self.path = path
        self.reader = open_log(path)
        self.channel = channel
        self.skip_s = skip_s
        self.warnings: list[str] = []
        self.pacing = Pacing(path.name, self.warnings.append)
        self.sender: Sender | None = None
        self.error = ""
        self.finished = threading.Event()
        self._halt = threading.Event()

    def run(self) -> None:
        import can

        self.sender = Sender(can.Bus(interface="virtual", channel=self.channel))
        try:
            self.sender.send_all(
                paced(self.reader, self.pacing, skip_s=self.skip_s, stop=self._halt)
            )
        except Exception as error:  # a damaged log ends the replay, said on screen
            self.error = f"{self.path.name}: unreadable after {self.sent} frames: {error}"
        finally:
            self.reader.stop()
            self.sender.bus.shutdown()
            self.finished.set()

    @property
    def sent(self) -> int:
        """Frames sent so far."""
        return self.sender.sent if self.sender is not None else 0

    def stop(self) -> None:
        self._halt.set()
        if self.is_alive():
            self.join(timeout=2)
