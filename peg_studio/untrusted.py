"""Reading the small files people hand each other (task files, graphs, scripts): regular
files only, of a bounded size, JSON of a bounded depth, so that a hostile or mistaken file
is one clear error, never a hang, an exhausted memory or a traceback."""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path
from typing import Any

from peg_studio.errors import PegError

MAX_FILE_BYTES = 16 << 20
"""The largest task, graph or script file read: far above any real one (a task file is a few
kB, a graph of 100 specs about 100 kB), far below what would strain memory."""


def read_regular_file(
    path: Path, what: str, error: type[PegError], max_bytes: int = MAX_FILE_BYTES
) -> bytes:
    """`path`'s bytes. Opened without blocking, so that a FIFO is refused instead of waited
    on; a folder or device is refused; a file over `max_bytes` is refused unread."""
    try:
        descriptor = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except FileNotFoundError:
        raise error(f"cannot read {what} {path}: not found; give an existing file") from None
    except OSError as failure:
        raise error(f"cannot read {what} {path}: {failure.strerror}") from None
    try:
        status = os.fstat(descriptor)
        if not stat.S_ISREG(status.st_mode):
            raise error(f"{what} {path} is not a regular file (a folder, FIFO or device)")
        if status.st_size > max_bytes:
            raise error(
                f"{what} {path} is {status.st_size:,} bytes, more than the {max_bytes:,} a "
                f"{what} may have"
            )
        with os.fdopen(descriptor, "rb", closefd=False) as file:
            data = file.read(max_bytes + 1)
    except OSError as failure:
        raise error(f"cannot read {what} {path}: {failure.strerror}") from None
    finally:
        os.close(descriptor)
    if len(data) > max_bytes:  # it grew since
        raise error(f"{what} {path} is more than the {max_bytes:,} bytes a {what} may have")
    return data


def load_json_file(path: Path, what: str, error: type[PegError]) -> Any:
    """The JSON value in `path` (`read_regular_file`); invalid or too deeply nested JSON is
    an `error` naming the file and the place, without quoting the input."""
    return parse_json(read_regular_file(path, what, error), f"{path}", what, error)


def parse_json(data: bytes | str, where: str, what: str, error: type[PegError]) -> Any:
    """`data` decoded as JSON; see `load_json_file`."""
    try:
        return json.loads(data)
    except RecursionError:
        raise error(f"{where}: {what} nests too deeply to read") from None
    except UnicodeDecodeError as failure:
        raise error(f"{where}: {what} is not UTF-8 text (byte {failure.start})") from None
    except json.JSONDecodeError as failure:
        raise error(
            f"{where}: not a JSON {what} ({failure.msg}: line {failure.lineno} column "
            f"{failure.colno})"
        ) from None
