"""One bad file in a sessions folder is that file's error; the rest are scored, nothing hangs.

Each hostile file is built here: a header map nested 500 levels deep, a cache whose header
nests as deep (with the text's right digest), a ``*.pegs`` link to ``/dev/zero``, a FIFO
named ``*.pegs`` (reading one would wait for a writer forever), a cache truncated while a
reader holds it.
"""

from __future__ import annotations

import json
import os
import struct
import subprocess
import sys

import pytest
from session_helpers import record_grid_session

from peg_studio.cli import main
from peg_studio.errors import SessionFormatError
from peg_studio.session import read_session
from peg_studio.session.cache import cache_path, text_digest

PREFIX = struct.Struct("<4sIQ")


def _nested(levels: int) -> object:
    value: object = "F"
    for _ in range(levels):
        value = [value]
    return value


def _with_header(text: bytes, **changes: object) -> bytes:
    first, rest = text.split(b"\n", 1)
    header = json.loads(first)
    header.update(changes)
    return json.dumps(header).encode() + b"\n" + rest


def _folder_with_good_takes(tmp_path):
    good = [record_grid_session(tmp_path, seed=seed) for seed in (1, 2)]
    return {str(session.path) for session in good}


def _score_json(paths: list[str], capsys) -> tuple[int, dict]:
    status = main(["score", *paths, "--format", "json"])
    return status, json.loads(capsys.readouterr().out)


def test_a_deeply_nested_map_is_that_files_error(tmp_path, capsys):
    good = _folder_with_good_takes(tmp_path)
    text = (tmp_path / os.path.basename(sorted(good)[0])).read_bytes()
    (tmp_path / "deep.pegs").write_bytes(_with_header(text, map=_nested(500)))
    status, document = _score_json([str(tmp_path)], capsys)
    assert status == 1
    assert {line["path"] for line in document["sessions"]} == good
    (error,) = document["errors"]
    assert error["path"].endswith("deep.pegs") and "nests deeper than" in error["error"]
    assert main(["check", str(tmp_path / "deep.pegs")]) == 1
    assert "nests deeper than" in capsys.readouterr().out


def test_deeply_nested_raw_values_are_that_files_error(tmp_path):
    session = record_grid_session(tmp_path, seed=3)
    lines = session.path.read_bytes().split(b"\n")
    deep = b"[" * 100_000 + b"1" + b"]" * 100_000  # text: json.dumps itself would give up
    lines[2] = lines[2].replace(b'"raw":{', b'"raw":{"a":' + deep + b",")
    hostile = tmp_path / "raw.pegs"
    hostile.write_bytes(b"\n".join(lines))
    with pytest.raises(SessionFormatError, match="nested too deeply"):
        read_session(hostile, use_cache=False)


def test_a_cache_with_a_deeply_nested_header_is_ignored(tmp_path):
    session = record_grid_session(tmp_path, seed=4)
    cache = cache_path(session.path).read_bytes()
    magic, version, length = PREFIX.unpack_from(cache)
    meta = json.loads(cache[PREFIX.size : PREFIX.size + length])
    meta["header"]["map"] = "DEEP"
    meta["source"] = {"sha256": text_digest(session.path.read_bytes())}
    deep = b"[" * 5000 + b'"F"' + b"]" * 5000
    block = json.dumps(meta, separators=(",", ":")).encode().replace(b'"DEEP"', deep)
    block += b" " * (-(len(block) + PREFIX.size) % 8)
    forged = PREFIX.pack(magic, version, len(block)) + block + cache[PREFIX.size + length :]
    cache_path(session.path).write_bytes(forged)
    assert read_session(session.path).header["map"] == session.header["map"]


def test_a_link_to_dev_zero_and_a_fifo_are_refused_without_reading(tmp_path):
    """Run as a user would, in a child with a deadline: a FIFO read would block forever."""
    good = _folder_with_good_takes(tmp_path)
    os.symlink("/dev/zero", tmp_path / "zero.pegs")
    os.mkfifo(tmp_path / "fifo.pegs")
    completed = subprocess.run(
        [sys.executable, "-m", "peg_studio", "score", str(tmp_path), "--format", "json"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert completed.returncode == 1, completed.stderr
    document = json.loads(completed.stdout)
    assert {line["path"] for line in document["sessions"]} == good
    errors = {os.path.basename(error["path"]): error["error"] for error in document["errors"]}
    assert set(errors) == {"zero.pegs", "fifo.pegs"}
    assert all("not a regular file" in error for error in errors.values())


TRUNCATE_UNDER_READER = """
import sys
from peg_studio.session import read_session
from peg_studio.session.cache import cache_path
session = read_session(sys.argv[1])
with open(cache_path(session.path), "r+b") as cache:
    cache.truncate(0)
print(len(session.raw), float(session.signals["d_goal"].sum()))
"""


def test_a_cache_truncated_while_a_reader_holds_it_does_not_crash(tmp_path):
    """A large cache (raw values of 4 MB) truncated by another process under a reader: a
    mapped cache would kill the reader with SIGBUS; the cache is read, so nothing happens."""
    session = record_grid_session(tmp_path, seed=5)
    cache = cache_path(session.path).read_bytes()
    magic, version, length = PREFIX.unpack_from(cache)
    meta = json.loads(cache[PREFIX.size : PREFIX.size + length])
    start = PREFIX.size + length + meta["raw"]["offset"]
    raw = b"[" + b" " * (4 << 20) + cache[start + 1 :]
    meta["raw"]["length"] = len(raw)
    block = json.dumps(meta, separators=(",", ":")).encode()
    block += b" " * (-(len(block) + PREFIX.size) % 8)
    head = PREFIX.pack(magic, version, len(block)) + block
    cache_path(session.path).write_bytes(head + cache[PREFIX.size + length : start] + raw)
    completed = subprocess.run(
        [sys.executable, "-c", TRUNCATE_UNDER_READER, str(session.path)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert completed.returncode == 0, (completed.returncode, completed.stderr)
    steps, total = completed.stdout.split()
    assert int(steps) == session.steps
    assert float(total) == float(session.signals["d_goal"].sum())


def test_a_cache_header_nested_just_within_the_decoder_is_that_files_error(tmp_path, capsys):
    """500 levels decode, but are too deep to freeze: the header is frozen when first used,
    and then the file is reported, not the batch aborted."""
    good = _folder_with_good_takes(tmp_path)
    session = record_grid_session(tmp_path / "crafted", seed=6)
    cache = cache_path(session.path).read_bytes()
    magic, version, length = PREFIX.unpack_from(cache)
    meta = json.loads(cache[PREFIX.size : PREFIX.size + length])
    meta["header"]["map"] = _nested(500)
    block = json.dumps(meta, separators=(",", ":")).encode()
    block += b" " * (-(len(block) + PREFIX.size) % 8)
    forged = PREFIX.pack(magic, version, len(block)) + block + cache[PREFIX.size + length :]
    cache_path(session.path).write_bytes(forged)
    status, document = _score_json([*sorted(good), str(session.path)], capsys)
    assert status == 1
    assert {line["path"] for line in document["sessions"]} == good
    (error,) = document["errors"]
    assert "nests too deeply" in error["error"]
