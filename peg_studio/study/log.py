"""The study log: one participant's session of a study, every event, append-only and crash-safe.

One JSON object per line. The file is created exclusively (never overwritten), each
record is one ``os.write`` of a whole line followed by an fsync (events are a few a
minute: each one is on disk before the study goes on), and a running study holds an
advisory lock on it, so a second `study run` of the same participant is refused while
the first runs. A record torn by a crash or power loss (the last line, without its
newline) is dropped when the log is read and cut off when it is reopened to resume.

The first record is the header (`type = "header"`): the format and its version, the
study's id and file digest, the participant, their number, condition, session and
block order. Every record has `type`, `seq` (0, 1, 2, ... in file order) and `time`
(UTC, ISO 8601).
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Mapping
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from peg_studio.errors import FileFormatError, PegError
from peg_studio.session.writer import iso_utc, jsonable, lock_file, sync_folder

__all__ = ["LOG_FORMAT", "LOG_VERSION", "StudyLog", "read_log"]

LOG_FORMAT = "peg-studio-study-log"
LOG_VERSION = 1


def read_log(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The records of a study log, a torn last line (a crash while writing it) left out.

    Raises FileFormatError naming file:line for a damaged line before the last, a file
    that does not start with a study-log header, or a newer format version.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as error:
        raise FileFormatError(path, f"cannot read the study log ({error.strerror})") from None
    return _parse(path, data)


def _parse(path: Path, data: bytes) -> list[dict[str, Any]]:
    complete = data[: data.rfind(b"\n") + 1]
    records: list[dict[str, Any]] = []
    for number, line in enumerate(complete.splitlines(), start=1):
        try:
            record = json.loads(line)
        except (UnicodeDecodeError, json.JSONDecodeError):
            raise FileFormatError(
                path,
                "not a JSON record; the log is damaged here (restore it from a backup)",
                number,
            ) from None
        if not isinstance(record, dict) or "type" not in record:
            raise FileFormatError(path, "a record without a type; the log is damaged here", number)
        records.append(record)
    if not records:
        raise FileFormatError(path, "no header; not a study log (or it was cut off at once)")
    header = records[0]
    if header.get("type") != "header" or header.get("format") != LOG_FORMAT:
        raise FileFormatError(path, f"not a {LOG_FORMAT} file (its first record is no header)", 1)
    if int(header.get("version", 0)) > LOG_VERSION:
        raise FileFormatError(
            path,
            f"format version {header['version']} is newer than this peg-studio reads "
            f"({LOG_VERSION}); update peg-studio",
            1,
        )
    return records


class StudyLog:
    """An open study log, appending; use `create` for a new one, `reopen` to resume."""

    def __init__(self, path: Path, fd: int, records: list[dict[str, Any]]) -> None:
        self.path = path
        self._fd: int | None = fd
        self.records = records

    @classmethod
    def create(cls, path: str | os.PathLike[str], header: Mapping[str, Any]) -> StudyLog:
        """A new log at `path` (refused if it exists) starting with `header`, on disk."""
        path = Path(path)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd = os.open(path, _FLAGS | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            raise PegError(f"{path} exists already; resume that participant instead") from None
        except OSError as error:
            raise PegError(f"cannot create the study log {path}: {error.strerror}") from None
        log = cls(path, fd, [])
        log._hold()
        log.append("header", format=LOG_FORMAT, version=LOG_VERSION, **header)
        sync_folder(path.parent)
        return log

    @classmethod
    def reopen(cls, path: str | os.PathLike[str]) -> StudyLog:
        """The log at `path`, to append to: a torn last record is cut off first."""
        path = Path(path)
        try:
            fd = os.open(path, os.O_RDWR | getattr(os, "O_CLOEXEC", 0))
        except OSError as error:
            raise PegError(f"cannot open the study log {path}: {error.strerror}") from None
        log = cls(path, fd, [])
        try:
            log._hold()
            with open(fd, "rb", closefd=False) as source:
                data = source.read()
            log.records = _parse(path, data)
            keep = data.rfind(b"\n") + 1
            if keep != len(data):
                os.ftruncate(fd, keep)
                os.fsync(fd)
            os.lseek(fd, 0, os.SEEK_END)
        except BaseException:
            log.close()
            raise
        return log

    @property
    def header(self) -> dict[str, Any]:
        return self.records[0]

    def append(self, kind: str, **fields: Any) -> dict[str, Any]:
        """Write one record (`type` = `kind`) and sync it to disk; returns the record."""
        if self._fd is None:
            raise PegError(f"the study log {self.path} is closed")
        record = {
            "type": kind,
            "seq": len(self.records),
            "time": iso_utc(datetime.now(UTC)),
            **jsonable(fields),
        }
        data = (json.dumps(record, ensure_ascii=False, separators=(",", ":")) + "\n").encode()
        view = memoryview(data)
        size = os.lseek(self._fd, 0, os.SEEK_END)
        try:
            while view:
                view = view[os.write(self._fd, view) :]
            os.fsync(self._fd)
        except OSError as error:
            with contextlib.suppress(OSError):  # never leave half a record behind
                os.ftruncate(self._fd, size)
            raise PegError(
                f"cannot write the study log {self.path}: {error.strerror}; "
                "free disk space and resume the participant"
            ) from None
        self.records.append(record)
        return record

    def of_type(self, *kinds: str) -> list[dict[str, Any]]:
        return [record for record in self.records if record["type"] in kinds]

    def close(self) -> None:
        if self._fd is not None:
            fd, self._fd = self._fd, None
            os.close(fd)

    def _hold(self) -> None:
        """Take the advisory lock a running study holds (released when its process dies)."""
        if self._fd is not None and not lock_file(self._fd):
            raise PegError(
                f"{self.path} is in use by a study running right now; finish or close that one"
            )


_FLAGS = os.O_WRONLY | os.O_APPEND | getattr(os, "O_CLOEXEC", 0)
