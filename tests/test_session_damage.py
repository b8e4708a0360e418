"""Damaged session files: a torn tail is recovered, anything else is one clear error."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from peg_studio.errors import SessionFormatError
from peg_studio.session import parse_session, read_session

FIXTURE = Path(__file__).parent / "fixtures" / "session-v3.pegs"
LINES = FIXTURE.read_text().splitlines(keepends=True)


def _edit(line: int, **changes) -> str:
    """The fixture with record `line` (1-based) changed; a value None removes the field."""
    record = json.loads(LINES[line - 1])
    for key, value in changes.items():
        if value is None:
            record.pop(key)
        else:
            record[key] = value
    edited = list(LINES)
    edited[line - 1] = json.dumps(record, separators=(",", ":")) + "\n"
    return "".join(edited)


def _signals(line: int, **values) -> str:
    record = json.loads(LINES[line - 1])
    return _edit(line, signals={**record["signals"], **values})


DAMAGE = {
    "empty": ("", None, "empty file"),
    "binary": ("\x89PNG\r\n\x1a\n\0\0\0", 1, "not a PeG Studio session"),
    "missing header": ("".join(LINES[1:]), 1, "line 1 is not a session header"),
    "foreign json": ('{"name": "something else"}\n', 1, "line 1 is not a session header"),
    "torn header": (LINES[0][:50], 1, "header is incomplete"),
    "header only": (LINES[0], 2, "reset record"),
    "torn reset": (LINES[0] + LINES[1][:30], 2, "cut off inside it"),
    "wrong version type": (_edit(1, version="2"), 1, "version must be an integer"),
    "unknown old version": (_edit(1, version=0), 1, "unknown format version 0"),
    "newer version": (_edit(1, version=9), 1, "newer than this PeG Studio reads"),
    "header field missing": (_edit(1, operator=None), 1, "lacks the field 'operator'"),
    "header wrong type": (_edit(1, seed="seven"), 1, "seed must be a number or null, got string"),
    "bad space": (_edit(1, action_space={"dtype": "complex", "shape": []}), 1, "dtype"),
    "action wrong type": (
        _edit(3, action="left"),
        3,
        "action must be a number or a list, got string",
    ),
    "action huge": (_edit(3, action=10**30), 3, "out of the int64 range"),
    "signal huge": (_signals(3, d_obs=10**400), 3, "out of the float64 range"),
    "signal wrong type": (_signals(3, d_obs="near"), 3, "signals.d_obs must be a number"),
    "signal boolean": (_signals(3, d_obs=True), 3, "signals.d_obs must be a number"),
    "signal missing": (_edit(3, signals={"d_obs": 1.0}), 3, "missing ['d_goal', 't', 'x', 'y']"),
    "observation list": (_edit(3, obs=[1, 2]), 3, "obs must be an integer, got list"),
    "raw not object": (_edit(3, raw=[1]), 3, "raw must be an object, got list"),
    "step repeated": (_edit(4, i=1), 4, "step 1 where step 2 was due"),
    "step missing": (_edit(3, i=2), 3, "step 2 where step 1 was due"),
    "unknown record": (_edit(3, type="teleport"), 3, "unknown record type 'teleport'"),
    "torn middle line": ("".join(LINES[:3]) + LINES[3][:40] + "\n" + "".join(LINES[4:]), 4, "JSON"),
    "not an object": ("".join(LINES[:3]) + "[1, 2]\n" + "".join(LINES[4:]), 4, "JSON object"),
    "not utf-8": ("".join(LINES[:3]) + "\udcff\n", 4, "not UTF-8"),
    "record after footer": ("".join(LINES) + LINES[-2], len(LINES) + 1, "after the footer"),
    "garbage after footer": ("".join(LINES) + "xx", len(LINES) + 1, "data after the footer"),
    "footer count": (_edit(len(LINES), steps=99), len(LINES), "footer says 99 steps"),
    "footer outcome": (_edit(len(LINES), outcome="won"), len(LINES), "unknown outcome 'won'"),
}


@pytest.mark.parametrize("name", DAMAGE)
def test_damage_is_one_clear_error_naming_file_and_line(tmp_path, name):
    text, line, message = DAMAGE[name]
    path = tmp_path / "damaged.pegs"
    path.write_bytes(text.encode("utf-8", "surrogateescape"))
    with pytest.raises(SessionFormatError) as caught:
        read_session(path)
    where = f"{path}:{line}: " if line is not None else f"{path}: "
    assert str(caught.value).startswith(where)
    assert message in str(caught.value)
    assert "\n" not in str(caught.value)


def test_missing_files_and_folders_are_clear_errors(tmp_path):
    with pytest.raises(SessionFormatError, match="no such file"):
        read_session(tmp_path / "nothing.pegs")
    (tmp_path / "folder.pegs").mkdir()
    with pytest.raises(SessionFormatError, match="is a folder, not a session file"):
        read_session(tmp_path / "folder.pegs")


def test_a_torn_final_record_is_dropped_and_marked_truncated(tmp_path):
    path = tmp_path / "torn.pegs"
    path.write_text("".join(LINES[:5]) + LINES[5][:30])
    session = read_session(path)
    full = read_session(FIXTURE, use_cache=False)
    assert session.truncated and session.outcome == "recovered" and session.duration_s is None
    steps = sum(json.loads(line)["type"] == "step" for line in LINES[:5])
    assert session.steps == steps
    assert np.array_equal(session.signals["d_goal"], full.signals["d_goal"][: steps + 1])


def test_truncation_at_every_byte_recovers_every_complete_record():
    data = FIXTURE.read_bytes()
    full = read_session(FIXTURE, use_cache=False)
    for cut in range(len(data) + 1):
        complete = data[:cut].count(b"\n")
        if complete < 2:
            with pytest.raises(SessionFormatError):
                parse_session(FIXTURE, data[:cut])
            continue
        session = parse_session(FIXTURE, data[:cut])
        kinds = [json.loads(line)["type"] for line in LINES[:complete]]
        assert session.steps == kinds.count("step")
        assert session.truncated == ("footer" not in kinds)
        assert np.array_equal(session.actions, full.actions[: session.steps])


def test_flipped_bytes_never_escape_as_anything_but_a_format_error():
    data = FIXTURE.read_bytes()
    rng = np.random.default_rng(0)
    path = FIXTURE
    outcomes = {"read": 0, "error": 0}
    for _ in range(400):
        damaged = bytearray(data)
        for position in rng.integers(0, len(data), size=int(rng.integers(1, 4))):
            damaged[position] ^= int(rng.integers(1, 256))
        try:
            parse_session(path, bytes(damaged))
            outcomes["read"] += 1
        except SessionFormatError as error:
            assert str(error).startswith(str(path))
            outcomes["error"] += 1
    assert outcomes["error"] > 300


def test_a_damaged_copy_does_not_use_the_original_cache(tmp_path):
    source = tmp_path / "good.pegs"
    shutil.copy(FIXTURE, source)
    assert read_session(source).steps > 0
    assert source.with_suffix(".pegc").exists()
    source.write_text(_edit(3, action="left"))
    with pytest.raises(SessionFormatError, match="action must be a number or a list, got string"):
        read_session(source)


def test_a_batch_with_every_kind_of_damage_scores_the_rest(tmp_path):
    from peg_studio.learn.scoring import score_paths

    folder = tmp_path / "mixed.txt"
    (folder / "nested.pegs").mkdir(parents=True)
    for index, (text, _, _) in enumerate(DAMAGE.values()):
        (folder / f"damaged-{index:02d}.pegs").write_bytes(text.encode("utf-8", "surrogateescape"))
    shutil.copy(FIXTURE, folder / "nested.pegs" / "good.pegs")
    (folder / "torn.pegs").write_text("".join(LINES[:6]) + LINES[6][:20])
    result = score_paths([folder])
    assert len(result.errors) == len(DAMAGE)
    assert all(error.error.startswith(error.path) for error in result.errors)
    truncated = {Path(line.path).name: line.truncated for line in result.sessions}
    assert truncated == {"good.pegs": False, "torn.pegs": True}
