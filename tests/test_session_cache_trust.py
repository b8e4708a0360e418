"""A cache beside a session is trusted only for the text it was made from; `check` compares them."""

from __future__ import annotations

import json
import shutil
import struct

from session_helpers import record_grid_session

from peg_studio.cli import main
from peg_studio.session import read_session
from peg_studio.session.cache import cache_path, text_digest

PREFIX = struct.Struct("<4sIQ")


def _forge(cache: bytes, **meta_changes) -> bytes:
    """`cache` with its metadata block changed, the arrays after it kept in place."""
    magic, version, length = PREFIX.unpack_from(cache)
    meta = json.loads(cache[PREFIX.size : PREFIX.size + length])
    for key, value in meta_changes.items():
        meta[key] = value
    block = json.dumps(meta, separators=(",", ":")).encode()
    block += b" " * (-(len(block) + PREFIX.size) % 8)
    return PREFIX.pack(magic, version, len(block)) + block + cache[PREFIX.size + length :]


def _takes(tmp_path):
    """A long complete take and a short one (stopped after 2 steps), in folders of their own."""
    long = record_grid_session(tmp_path / "long", seed=1)
    short = record_grid_session(tmp_path / "short", seed=2, stop_after=2)
    assert long.steps > 2 and short.steps == 2
    return long, short


def test_another_takes_cache_beside_a_session_is_not_used(tmp_path):
    long, short = _takes(tmp_path)
    shutil.copy(cache_path(long.path), cache_path(short.path))
    read = read_session(short.path)
    assert read.steps == 2 and read.seed == short.seed


def test_a_cache_claiming_the_texts_digest_but_lying_is_an_error_in_check(tmp_path, capsys):
    long, short = _takes(tmp_path)
    digest = text_digest(short.path.read_bytes())
    forged = _forge(cache_path(long.path).read_bytes(), source={"sha256": digest})
    cache_path(short.path).write_bytes(forged)
    assert main(["check", str(short.path)]) == 1
    out = capsys.readouterr().out
    assert "disagrees with the text" in out and cache_path(short.path).name in out


def test_a_cache_hiding_a_session_as_discarded_is_an_error_in_check(tmp_path, capsys):
    long, _ = _takes(tmp_path)
    forged = _forge(cache_path(long.path).read_bytes(), outcome="discarded")
    cache_path(long.path).write_bytes(forged)
    assert main(["check", str(long.path)]) == 1
    assert "(outcome)" in capsys.readouterr().out


def test_check_calls_a_session_with_its_own_cache_clean(tmp_path, capsys):
    long, _ = _takes(tmp_path)
    assert cache_path(long.path).exists()
    assert main(["check", str(long.path)]) == 0
    assert "error" not in capsys.readouterr().out
