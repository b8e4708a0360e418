"""The columnar cache beside a session file (``NAME.pegs`` -> ``NAME.pegc``): reads without parsing.

Layout: the magic ``PEGC``, a little-endian u32 cache version, a u64 length, a
JSON block (the source's identity, the session's metadata, and each array's
dtype, shape and offset), then the arrays' bytes, each 8-byte aligned. A read
reads the file whole (about the size of the session's columns) and makes
zero-copy ``numpy.frombuffer`` views of it. It is not mapped: a file mapped into
memory that another process truncates kills the reader with SIGBUS on the next
page it touches, and a shared folder is written by others. The cache is
replaced atomically, never rewritten in place.

The cache is valid only for the text it was made from: it holds the SHA-256
digest of the file's bytes, and a read hashes the text again (a shared folder's
cache may have been crafted to score another take; size and modification time
prove nothing), and only for the format version it was upgraded to (a newer
reader upgrades the text again). Anything else (a stale, damaged or foreign
cache) is ignored and the text is read instead; the cache never causes an error.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import struct
from pathlib import Path
from stat import S_ISREG
from types import MappingProxyType
from typing import Any

import numpy as np

from peg_studio.session.format import FORMAT_VERSION, SESSION_SUFFIX
from peg_studio.session.model import Pause, Session, thaw

CACHE_SUFFIX = ".pegc"
MAGIC = b"PEGC"
CACHE_VERSION = 1
_PREFIX = struct.Struct("<4sIQ")
_ARRAYS = ("observations", "actions", "rewards", "sim_time", "host_time")


def cache_path(path: Path) -> Path:
    """``NAME.pegs`` -> ``NAME.pegc``; a file with another suffix keeps it: ``NAME.txt.pegc``."""
    return Path(_cache_name(os.fspath(path)))


def _cache_name(name: str) -> str:
    """`cache_path` on a path's text, suffixes as pathlib finds them (building `Path` objects
    costs a batch read a few percent)."""
    base = os.path.basename(name)
    dot = base.rfind(".")
    if 0 < dot < len(base) - 1 and base[dot:] == SESSION_SUFFIX:
        return name[: -len(SESSION_SUFFIX)] + CACHE_SUFFIX
    return name + CACHE_SUFFIX


def new_digest() -> hashlib._Hash:
    """The hash of a session's text that its cache carries; the writer feeds it each record
    as it writes. SHA-256: the fastest hashlib digest where the CPU has SHA instructions
    (about 1 GB/s; BLAKE2b took twice as long on an 8 kB session)."""
    return hashlib.sha256()


def text_digest(data: bytes) -> str:
    """The digest of a whole session text, as `new_digest` computes it."""
    digest = new_digest()
    digest.update(data)
    return digest.hexdigest()


def write(session: Session, digest: str) -> None:
    """Write the cache of a complete session whose text has `digest` (`text_digest`).

    Best effort and atomic (a temporary file renamed into place): a folder that
    cannot be written (read-only, full, not ours) simply keeps no cache. The
    arrays go to the file as they are, without a copy.
    """
    blocks: list[memoryview | bytes] = []
    arrays: dict[str, Any] = {}
    offset = 0

    def add(name: str, dtype: np.dtype[Any], shape: list[int], *rows: np.ndarray) -> None:
        nonlocal offset
        arrays[name] = {"dtype": dtype.str, "shape": shape, "offset": offset}
        length = 0
        for row in rows:
            blocks.append(np.ascontiguousarray(row).reshape(-1).view(np.uint8).data)
            length += row.nbytes
        blocks.append(b"\0" * (-length % 8))
        offset += length + len(blocks[-1])

    for name in _ARRAYS:
        array = getattr(session, name)
        add(name, array.dtype, list(array.shape), array)
    names = list(session.signals)
    columns = [np.asarray(session.signals[name], dtype=np.float64) for name in names]
    add("signals", np.dtype(np.float64), [len(names), len(session.sim_time)], *columns)
    if isinstance(session.raw_source, memoryview):  # JSON already: the writer's, or a cache's
        raw_json: memoryview | bytes = session.raw_source
    else:
        raw_json = json.dumps(thaw(session.raw), separators=(",", ":")).encode()
    meta = {
        "source": {"sha256": digest},
        "header": thaw(session.header),
        "format_version": session.format_version,
        "outcome": session.outcome,
        "truncated": session.truncated,
        "duration_s": session.duration_s,
        "episode_over": session.episode_over,
        "clock_jump_s": session.clock_jump_s,
        "pauses": [list(pause) for pause in session.pauses],
        "signal_names": names,
        "arrays": arrays,
        "raw": {"offset": offset, "length": len(raw_json)},
    }
    meta_json = json.dumps(meta, separators=(",", ":")).encode()
    meta_json += b" " * (-(len(meta_json) + _PREFIX.size) % 8)
    target = cache_path(session.path)
    temporary = target.with_name(f".{target.name}.{os.getpid()}.tmp")
    try:
        with open(temporary, "wb") as out:
            out.write(_PREFIX.pack(MAGIC, CACHE_VERSION, len(meta_json)))
            out.write(meta_json)
            out.writelines(blocks)
            out.write(raw_json)
        os.replace(temporary, target)
    except OSError:
        # on a read-only file system even removing a file that is not there fails (EROFS)
        with contextlib.suppress(OSError):
            temporary.unlink(missing_ok=True)


def load(path: Path, digest: str) -> Session | None:
    """The cached session of `path`, whose text has `digest` (`text_digest`), or None when
    there is no valid cache."""
    try:
        buffer = _contents(_cache_name(os.fspath(path)))
        magic, version, meta_length = _PREFIX.unpack_from(buffer)
        if magic != MAGIC or version != CACHE_VERSION:
            return None
        start = _PREFIX.size + meta_length
        meta = json.loads(buffer[_PREFIX.size : start])
        if meta["source"] != {"sha256": digest} or meta["header"]["version"] != FORMAT_VERSION:
            return None
        raw = meta["raw"]
        raw_start = start + raw["offset"]
        if len(buffer) != raw_start + raw["length"]:
            return None

        def view(spec: dict[str, Any]) -> np.ndarray:
            shape = spec["shape"]
            return np.frombuffer(
                buffer, np.dtype(spec["dtype"]), math.prod(shape), start + spec["offset"]
            ).reshape(shape)

        arrays = {name: view(spec) for name, spec in meta["arrays"].items()}
        signal_matrix = arrays.pop("signals")
        return Session(
            path=path,
            header_record=meta["header"],
            format_version=meta["format_version"],
            signals=MappingProxyType(dict(zip(meta["signal_names"], signal_matrix, strict=True))),
            pauses=tuple(Pause(*pause) for pause in meta["pauses"]),
            outcome=meta["outcome"],
            truncated=meta["truncated"],
            duration_s=meta["duration_s"],
            episode_over=meta["episode_over"],
            clock_jump_s=meta.get("clock_jump_s"),  # absent from caches written before it
            raw_source=memoryview(buffer)[raw_start : raw_start + raw["length"]],
            **arrays,
        )
    except (OSError, ValueError, KeyError, TypeError, RecursionError, struct.error):
        return None  # RecursionError: metadata nested too deeply to decode


def _contents(path: str) -> bytes:
    """The cache's bytes, read (not mapped: see the module doc); only a regular file's."""
    descriptor = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    try:
        status = os.fstat(descriptor)
        if not S_ISREG(status.st_mode):
            raise OSError(f"{path} is not a regular file")
        data = os.read(descriptor, status.st_size)
        if len(data) == status.st_size:
            return data
        return data + b"".join(iter(lambda: os.read(descriptor, 1 << 20), b""))
    finally:
        os.close(descriptor)


def disagreement(session: Session) -> str | None:
    """What the cache beside `session`'s file (read from its text) says differently, when a
    read would trust it (it carries the text's digest), else None; `check` reports it, since
    anyone who can write the folder can craft a cache with the right digest."""
    try:
        with open(session.path, "rb") as text:
            digest = hashlib.file_digest(text, new_digest).hexdigest()
    except OSError:
        return None
    cached = load(Path(session.path), digest)
    if cached is None:
        return None
    if thaw(cached.header) != thaw(session.header):
        return "header"
    for name in (*_ARRAYS, "signals"):
        mine, theirs = getattr(cached, name), getattr(session, name)
        if name == "signals":
            if list(mine) != list(theirs):
                return "signals"
            mine, theirs = list(mine.values()), list(theirs.values())
        else:
            mine, theirs = [mine], [theirs]
        for left, right in zip(mine, theirs, strict=True):
            if left.shape != right.shape or not np.array_equal(left, right, equal_nan=True):
                return name
    if thaw(cached.raw) != thaw(session.raw):
        return "raw"
    for name in (
        "format_version",
        "pauses",
        "outcome",
        "truncated",
        "duration_s",
        "episode_over",
        "clock_jump_s",
    ):
        if getattr(cached, name) != getattr(session, name):
            return name
    return None
