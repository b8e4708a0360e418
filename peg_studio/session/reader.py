"""Reading session files: the validating text parser, the cached fast path, and folder walking."""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from stat import S_ISDIR
from typing import Any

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


def read_session(path: str | os.PathLike[str], *, use_cache: bool = True) -> Session:
    """Read and validate one session file.

    The columnar cache beside the file (written when a recording closes) is used
    when it matches the file; otherwise the text is parsed and validated, and the
    cache is refreshed for a complete session (best effort: a read-only folder is fine).

    Raises:
        SessionFormatError: the file is missing, not a session, or damaged anywhere
            but a torn final record; the message names the file, line and problem.
    """
    path = Path(path)
    try:
        stat = path.stat()
    except FileNotFoundError:
        raise SessionFormatError(path, "no such file") from None
    except OSError as error:
        raise SessionFormatError(path, f"cannot read: {error.strerror}") from None
    if S_ISDIR(stat.st_mode):
        raise SessionFormatError(
            path,
            f"is a folder, not a session file; pass it to read the {SESSION_SUFFIX} files inside",
        )
    try:
        data = _read_text(path, stat.st_size)
    except OSError as error:
        raise SessionFormatError(path, f"cannot read: {error.strerror}") from None
    if use_cache:
        cached = cache.load(path, data)
        if cached is not None:
            return cached
    session = parse_session(path, data)
    if use_cache and not session.truncated:
        cache.write(session, cache.text_digest(data))
    return session


def _read_text(path: Path, size: int) -> bytes:
    """The file's bytes, in one system call when it is still `size` long (warm scoring reads
    thousands of small files: `Path.read_bytes` cost a third more)."""
    descriptor = os.open(path, os.O_RDONLY)
    try:
        data = os.read(descriptor, size)
        if len(data) < size or len(data) == 0:  # a short read, or it changed since: read on
            data += b"".join(iter(lambda: os.read(descriptor, 1 << 20), b""))
        return data
    finally:
        os.close(descriptor)


def _decode_lines(path: Path, data: bytes) -> tuple[list[Line], bool]:
    if not data:
        raise SessionFormatError(
            path, "empty file, not a session (a session starts with a header line)"
        )
    chunks = data.split(b"\n")
    torn = chunks.pop() != b""
    if not chunks:
        if data.lstrip().startswith(b'{"type":"header"'):
            raise SessionFormatError(
                path, "the header is incomplete: the file was cut off while it was being created", 1
            )
        raise SessionFormatError(
            path, "not a PeG Studio session: line 1 is not a session header", 1
        )
    records: list[Line] = []
    for number, chunk in enumerate(chunks, 1):
        try:
            record = json.loads(chunk.decode("utf-8"))
        except UnicodeDecodeError as error:
            problem, short = f"not UTF-8 text (byte {error.start} of the line)", "not UTF-8 text"
        except ValueError as error:
            problem, short = f"not a JSON record ({getattr(error, 'msg', error)})", "not JSON"
        else:
            if isinstance(record, dict):
                records.append((number, record))
                continue
            problem = f"a record must be a JSON object, got {type(record).__name__}"
            short = "not a JSON object"
        if number == 1:
            problem = f"not a PeG Studio session: line 1 is not a session header ({short})"
        raise SessionFormatError(path, problem, number)
    return records, torn


def parse_session(path: Path, data: bytes) -> Session:
    """Validate and decode the text of a session file (any known format version)."""
    records, torn = _decode_lines(path, data)
    _, header = records[0]
    if header.get("type") != "header" or header.get("format") != FORMAT_NAME:
        raise SessionFormatError(
            path, "not a PeG Studio session: line 1 is not a session header", 1
        )
    version = upgrade(path, header, records[1:])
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

    if len(records) < 2 or records[1][1].get("type") != "reset":
        line = records[1][0] if len(records) > 1 else 2
        problem = "the reset record (sample 0) must follow the header"
        if len(records) < 2 and torn:
            problem += ", but the file was cut off inside it: there is no sample to recover"
        raise SessionFormatError(path, problem, line)
    builder.add_sample(*sample(*records[1]))
    plain_step = _plain_step_check(names, obs_space, action_space)
    footer: dict[str, Any] | None = None
    for line, record in records[2:]:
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
        else:
            raise SessionFormatError(path, f"unknown record type {kind!r}", line)
    if footer is not None and torn:
        raise SessionFormatError(path, "data after the footer", len(records) + 1)
    if footer is None:
        return builder.build(path, outcome="recovered", truncated=True, duration_s=None)
    return builder.build(
        path,
        outcome=footer["outcome"],
        truncated=False,
        duration_s=duration,
        episode_over=footer.get("episode_over"),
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
