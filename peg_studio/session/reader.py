"""Reading session files: the validating text parser, the cached fast path, and folder walking."""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from stat import S_ISDIR, S_ISREG
from typing import TYPE_CHECKING, Any

from peg_studio.errors import SessionFormatError
from peg_studio.session import cache
from peg_studio.session.format import (
    FORMAT_NAME,
    INT64_MAX,
    INT64_MIN,
    OUTCOMES,
    SESSION_SUFFIX,
    Line,
    check_float,
    check_header,
    check_int,
    check_signals,
    check_value,
    require,
    upgrade,
)
from peg_studio.session.model import Session, SessionBuilder

if TYPE_CHECKING:
    import hashlib


READ_WHOLE_BYTES = 4 << 20
"""A session text up to this size is read whole, once, for its digest and its parse; a
larger one is streamed in blocks of `BLOCK_BYTES` (hashed, then parsed only if its cache
does not fit), so that reading it holds its columns, not its text."""
BLOCK_BYTES = 1 << 20


def read_session(path: str | os.PathLike[str], *, use_cache: bool = True) -> Session:
    """Read and validate one session file.

    The columnar cache beside the file (written when a recording closes) is used
    when it matches the file; otherwise the text is parsed and validated, and the
    cache is refreshed for a complete session (best effort: a read-only folder is fine).
    Only a regular file is read: a FIFO, a device (a link to ``/dev/zero``) or a socket
    is refused before any byte is read, so that it can neither hang nor fill memory.

    Raises:
        SessionFormatError: the file is missing, not a session, or damaged anywhere
            but a torn final record; the message names the file, line and problem.
    """
    path = Path(path)
    try:
        # O_NONBLOCK: opening a FIFO waits for a writer otherwise; a regular file ignores it
        descriptor = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except FileNotFoundError:
        raise SessionFormatError(path, "no such file") from None
    except OSError as error:
        raise SessionFormatError(path, f"cannot read: {error.strerror}") from None
    try:
        size = _regular_size(path, descriptor)
        if size <= READ_WHOLE_BYTES:
            data = _read_all(descriptor, size)
            digest = cache.text_digest(data) if use_cache else ""
            if use_cache and (cached := cache.load(path, digest)) is not None:
                return cached
            session = parse_session(path, data)
        else:
            if use_cache:
                digest = _stream_digest(descriptor)
                if (cached := cache.load(path, digest)) is not None:
                    return cached
                os.lseek(descriptor, 0, os.SEEK_SET)
            hashed = cache.new_digest()
            session = _parse(path, _Lines(_blocks(descriptor, hashed)))
            digest = hashed.hexdigest()
    except OSError as error:
        raise SessionFormatError(path, f"cannot read: {error.strerror}") from None
    finally:
        os.close(descriptor)
    if use_cache and not session.truncated:
        cache.write(session, digest)
    return session


def _regular_size(path: Path, descriptor: int) -> int:
    """The size of the open file, which must be a regular file."""
    mode = os.fstat(descriptor)
    if S_ISDIR(mode.st_mode):
        raise SessionFormatError(
            path,
            f"is a folder, not a session file; pass it to read the {SESSION_SUFFIX} files inside",
        )
    if not S_ISREG(mode.st_mode):
        raise SessionFormatError(
            path, "is not a regular file (a device, FIFO or socket), so it is not read"
        )
    return mode.st_size


def _read_all(descriptor: int, size: int) -> bytes:
    """The file's bytes, in one system call when it is still `size` long (warm scoring reads
    thousands of small files: `Path.read_bytes` cost a third more)."""
    data = os.read(descriptor, size)
    if len(data) < size or len(data) == 0:  # a short read, or it changed since: read on
        data += b"".join(iter(lambda: os.read(descriptor, 1 << 20), b""))
    return data


def _blocks(descriptor: int, digest: hashlib._Hash | None = None) -> Iterator[bytes]:
    """The file's bytes from its current offset, `BLOCK_BYTES` at a time, each fed to
    `digest` when given."""
    while block := os.read(descriptor, BLOCK_BYTES):
        if digest is not None:
            digest.update(block)
        yield block


def _stream_digest(descriptor: int) -> str:
    digest = cache.new_digest()
    for _ in _blocks(descriptor, digest):
        pass
    return digest.hexdigest()


class _Lines:
    """The complete lines of a text given in blocks, without their newlines; after the
    iteration, `tail` is what followed the last newline (a torn record, or b"")."""

    def __init__(self, blocks: Iterable[bytes]) -> None:
        self._blocks = blocks
        self.tail = b""

    def __iter__(self) -> Iterator[bytes]:
        for block in self._blocks:
            parts = (self.tail + block).split(b"\n") if self.tail else block.split(b"\n")
            self.tail = parts.pop()
            yield from parts


def _records(path: Path, lines: _Lines) -> Iterator[Line]:
    """The decoded records of `lines` with their line numbers."""
    number = 0
    for number, chunk in enumerate(lines, 1):
        try:
            record = json.loads(chunk.decode("utf-8"))
        except UnicodeDecodeError as error:
            problem, short = f"not UTF-8 text (byte {error.start} of the line)", "not UTF-8 text"
        except RecursionError:
            problem, short = "a record nested too deeply to read", "nested too deeply"
        except ValueError as error:
            problem, short = f"not a JSON record ({getattr(error, 'msg', error)})", "not JSON"
        else:
            if isinstance(record, dict):
                yield number, record
                continue
            problem = f"a record must be a JSON object, got {type(record).__name__}"
            short = "not a JSON object"
        if number == 1:
            problem = f"not a PeG Studio session: line 1 is not a session header ({short})"
        raise SessionFormatError(path, problem, number)
    if number == 0:  # no newline: the whole text is the tail
        if not lines.tail:
            raise SessionFormatError(
                path,
                "empty file, not a session (a session starts with a header line): its "
                "recording failed before writing anything (a full disk?); delete it",
            )
        if lines.tail.lstrip().startswith(b'{"type":"header"'):
            raise SessionFormatError(
                path, "the header is incomplete: the file was cut off while it was being created", 1
            )
        raise SessionFormatError(
            path, "not a PeG Studio session: line 1 is not a session header", 1
        )


def parse_session(path: Path, data: bytes) -> Session:
    """Validate and decode the text of a session file (any known format version)."""
    return _parse(path, _Lines([data] if data else []))


def _parse(path: Path, lines: _Lines) -> Session:
    """Validate and decode a session's lines, a record at a time (the text is never held
    whole: a long take is read into its columns as it streams)."""
    try:
        return _parse_records(path, lines)
    except RecursionError:  # raw values nested deeper than the encoder goes
        raise SessionFormatError(path, "a record nested too deeply to read") from None


def _parse_records(path: Path, lines: _Lines) -> Session:
    records = _records(path, lines)
    _, header = next(records)
    if header.get("type") != "header" or header.get("format") != FORMAT_NAME:
        raise SessionFormatError(
            path, "not a PeG Studio session: line 1 is not a session header", 1
        )
    version, record_upgrade = upgrade(path, header)
    check_header(path, header)
    # The raw values stay JSON text until asked for: scoring never looks, the cache stores it.
    builder = SessionBuilder(header, version, raw_as_json=True)
    names = builder.signal_names
    obs_space, action_space = header["observation_space"], header["action_space"]

    def sample(line: int, record: dict[str, Any]) -> tuple[float, float, Any, dict[str, float]]:
        return (
            check_float(
                path, line, "sim_time", require(path, line, record, "sim_time", (int, float))
            ),
            check_float(
                path, line, "host_time", require(path, line, record, "host_time", (int, float))
            ),
            check_value(
                path, line, "obs", require(path, line, record, "obs", (int, float, list)), obs_space
            ),
            check_signals(path, line, require(path, line, record, "signals", (dict, list)), names),
        )

    first = next(records, None)
    if first is not None and record_upgrade is not None:
        record_upgrade(*first)
    if first is None or first[1].get("type") != "reset":
        line = first[0] if first is not None else 2
        problem = "the reset record (sample 0) must follow the header"
        if first is None and lines.tail:
            problem += ", but the file was cut off inside it: there is no sample to recover"
        raise SessionFormatError(path, problem, line)
    builder.add_sample(*sample(*first))
    plain_step = _plain_step_check(names, obs_space, action_space)
    footer: dict[str, Any] | None = None
    last_line = first[0]
    for line, record in records:
        last_line = line
        if record_upgrade is not None:
            record_upgrade(line, record)
        kind = record.get("type")
        if footer is None and kind == "step" and plain_step(record, builder):
            builder.add_step_record(record)
            continue
        if footer is not None:
            raise SessionFormatError(path, f"a {kind!r} record after the footer", line)
        if kind == "step":
            index = check_int(path, line, "i", require(path, line, record, "i", int))
            if index != builder.steps + 1:
                raise SessionFormatError(
                    path,
                    f"step {index} where step {builder.steps + 1} was due (lost or repeated step)",
                    line,
                )
            if builder.paused:
                raise SessionFormatError(path, f"step {index} recorded while paused", line)
            sim_time, host_time, observation, signals = sample(line, record)
            action = check_value(
                path,
                line,
                "action",
                require(path, line, record, "action", (int, float, list)),
                action_space,
            )
            raw = require(path, line, record, "raw", dict)
            reward = check_float(
                path, line, "reward", require(path, line, record, "reward", (int, float))
            )
            builder.add_step(sim_time, host_time, action, raw, reward, observation, signals)
        elif kind in ("pause", "resume"):
            index = check_int(path, line, "i", require(path, line, record, "i", int))
            host_time = check_float(
                path, line, "host_time", require(path, line, record, "host_time", (int, float))
            )
            if index != builder.steps + 1 or builder.paused == (kind == "pause"):
                raise SessionFormatError(path, f"unexpected {kind} before step {index}", line)
            (builder.pause if kind == "pause" else builder.resume)(host_time)
        elif kind == "footer":
            footer = record
            outcome = require(path, line, record, "outcome", str)
            if outcome not in OUTCOMES:
                raise SessionFormatError(
                    path, f"unknown outcome {outcome!r} (known: {', '.join(OUTCOMES)})", line
                )
            steps = check_int(path, line, "steps", require(path, line, record, "steps", int))
            if steps != builder.steps:
                raise SessionFormatError(
                    path, f"the footer says {steps} steps but the file holds {builder.steps}", line
                )
            duration = check_float(
                path, line, "duration_s", require(path, line, record, "duration_s", (int, float))
            )
            require(path, line, record, "end_time", str)
            if "episode_over" in record:
                require(path, line, record, "episode_over", bool)
            if "clock_jump_s" in record:
                check_float(
                    path,
                    line,
                    "clock_jump_s",
                    require(path, line, record, "clock_jump_s", (int, float)),
                )
        else:
            raise SessionFormatError(path, f"unknown record type {kind!r}", line)
    if footer is not None and lines.tail:
        raise SessionFormatError(path, "data after the footer", last_line + 1)
    if footer is None:
        return builder.build(path, outcome="recovered", truncated=True, duration_s=None)
    return builder.build(
        path,
        outcome=footer["outcome"],
        truncated=False,
        duration_s=duration,
        episode_over=footer.get("episode_over"),
        clock_jump_s=footer.get("clock_jump_s"),
    )


def _plain_value_check(space: dict[str, Any]) -> Callable[[Any], bool]:
    """A quick test that a value is exactly what the writer writes (else it is checked in full)."""
    if space["dtype"] == "float64" and len(space["shape"]) == 1:
        size = space["shape"][0]
        return lambda value: (
            type(value) is list and len(value) == size and all(type(v) is float for v in value)
        )
    if space["dtype"] == "int64" and not space["shape"]:
        return lambda value: type(value) is int and INT64_MIN <= value <= INT64_MAX
    return lambda value: False


def _plain_step_check(
    names: list[str], obs_space: dict[str, Any], action_space: dict[str, Any]
) -> Callable[[dict[str, Any], SessionBuilder], bool]:
    """The fast path of the text reader: a step record of plain, valid types needs no
    field-by-field walk; anything else takes the slow path, which names the problem."""
    wanted = set(names)
    plain_obs, plain_action = _plain_value_check(obs_space), _plain_value_check(action_space)

    def check(record: dict[str, Any], builder: SessionBuilder) -> bool:
        signals = record.get("signals")
        return (
            record.get("i") == builder.steps + 1
            and type(record["i"]) is int
            and not builder.paused
            and type(record.get("sim_time")) is float
            and type(record.get("host_time")) is float
            and type(record.get("reward")) is float
            and type(record.get("raw")) is dict
            and plain_obs(record.get("obs"))
            and plain_action(record.get("action"))
            and type(signals) is dict
            and signals.keys() == wanted
            and all(type(value) is float for value in signals.values())
        )

    return check


def iter_session_paths(paths: Iterable[str | os.PathLike[str]]) -> Iterator[Path]:
    """Every session file named or inside the named folders (recursively, sorted), in order.

    A named file is yielded whatever its suffix (the reader judges its content; a
    missing one fails there with a clear error); inside folders only ``*.pegs`` files count.
    A file reached twice (named and inside a named folder, overlapping folders) is
    yielded once, so that no demonstration is scored or ranked against itself.
    """
    seen: set[str] = set()
    for given in paths:
        path = Path(given)
        if path.is_dir():
            yield from _walk(path, os.path.realpath(path), seen)
            continue
        real = os.path.realpath(path)
        if real not in seen:
            seen.add(real)
            yield path


def _walk(folder: Path, real_folder: str, seen: set[str]) -> Iterator[Path]:
    """`folder`'s session files, then its subfolders' (each sorted by name), not following
    links to folders; `real_folder` is its real path, so only links need resolving (resolving
    every file's path cost more than reading its cache)."""
    try:
        with os.scandir(folder) as scan:
            entries = sorted(scan, key=lambda entry: entry.name)
    except OSError:
        return
    subfolders = []
    for entry in entries:
        if entry.is_dir():
            if not entry.is_symlink():
                subfolders.append(entry.name)
        elif entry.name.endswith(SESSION_SUFFIX):
            if entry.is_symlink():
                real = os.path.realpath(entry.path)
            else:
                real = os.path.join(real_folder, entry.name)
            if real not in seen:
                seen.add(real)
                yield folder / entry.name
    for name in subfolders:
        yield from _walk(folder / name, os.path.join(real_folder, name), seen)
