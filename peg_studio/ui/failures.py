"""Failures shown to a person: what went wrong and what to do, never a traceback.

`setup_logging` opens the studio's log file under `peg_studio.paths.user_log_dir()`;
`describe_failure` turns any exception into a `Failure` message that names the
log file, and writes the full traceback there.
"""

from __future__ import annotations

import logging
import traceback
from dataclasses import dataclass
from pathlib import Path

from peg_studio.errors import Cancelled, DeviceError, PegError
from peg_studio.paths import user_log_dir

LOG_NAME = "studio.log"
_log = logging.getLogger("peg_studio.ui")


@dataclass(frozen=True)
class Failure:
    """A failed operation as the user reads it."""

    title: str
    what: str
    todo: str
    log_path: Path | None

    def lines(self) -> list[str]:
        """The message, one line per item, ending with where the details are."""
        lines = [self.what, self.todo]
        if self.log_path is not None:
            lines.append(f"Details: {self.log_path}")
        return lines


def setup_logging(log_dir: Path | None = None) -> Path:
    """Send the studio's log records to `<log_dir>/studio.log` (appending); return its path.

    Falls back to no file, silently, when the directory cannot be created, so a
    read-only home never stops the studio from starting.
    """
    directory = Path(log_dir) if log_dir is not None else user_log_dir()
    path = directory / LOG_NAME
    root = logging.getLogger("peg_studio")
    for handler in list(root.handlers):
        if isinstance(handler, logging.FileHandler) and Path(handler.baseFilename).name == LOG_NAME:
            if Path(handler.baseFilename) == path:
                return path
            root.removeHandler(handler)  # one studio log at a time
            handler.close()
    try:
        directory.mkdir(parents=True, exist_ok=True)
        handler = logging.FileHandler(path, encoding="utf-8")
    except OSError:
        return path
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root.addHandler(handler)
    root.setLevel(logging.INFO)
    return path


def log_path() -> Path | None:
    """The file the studio's log goes to, if one is open."""
    for handler in logging.getLogger("peg_studio").handlers:
        if isinstance(handler, logging.FileHandler):
            return Path(handler.baseFilename)
    return None


def describe_failure(error: BaseException, doing: str, details: str | None = None) -> Failure:
    """Log `error` with its traceback (or `details`, e.g. from a worker) and say it plainly.

    `doing` completes "... while <doing>", e.g. "saving the recording".
    """
    trace = details or "".join(traceback.format_exception(error))
    _log.error("failed while %s: %s\n%s", doing, error, trace)
    where = log_path()
    if isinstance(error, Cancelled):
        return Failure("Cancelled", f"Stopped {doing}.", "Start it again when you are ready.", None)
    if isinstance(error, DeviceError):
        return Failure(
            "Input device problem",
            str(error),
            "Check the cable or pick another input device on the Home screen.",
            where,
        )
    if isinstance(error, PegError):
        return Failure(
            f"Could not finish {doing}", str(error), "Fix the input above and try again.", where
        )
    if isinstance(error, OSError):
        return Failure(
            f"Could not finish {doing}",
            f"A file could not be read or written: {error}",
            "Check that the folder exists and that you may write to it, then try again.",
            where,
        )
    return Failure(
        f"Something went wrong while {doing}",
        f"{type(error).__name__}: {error}",
        "Try again; if it keeps happening, send the log file to the developers.",
        where,
    )
