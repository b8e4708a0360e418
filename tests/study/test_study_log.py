"""The study log: append-only, a torn last record dropped and cut off on reopening, damage
named by file and line, one writer at a time."""

from __future__ import annotations

import json

import pytest

from peg_studio.errors import FileFormatError, PegError
from peg_studio.study.log import StudyLog, read_log


def test_records_are_appended_in_order_and_read_back(tmp_path):
    log = StudyLog.create(tmp_path / "log.jsonl", {"participant": "P01"})
    log.append("note", text="hello")
    log.close()
    records = read_log(tmp_path / "log.jsonl")
    assert [r["type"] for r in records] == ["header", "note"]
    assert [r["seq"] for r in records] == [0, 1] and records[0]["participant"] == "P01"
    with pytest.raises(PegError, match="exists already; resume that participant"):
        StudyLog.create(tmp_path / "log.jsonl", {})


def test_a_torn_last_record_is_dropped_and_cut_off_when_reopened(tmp_path):
    path = tmp_path / "log.jsonl"
    StudyLog.create(path, {}).close()
    with open(path, "ab") as handle:
        handle.write(b'{"type":"note","te')  # the power went off here
    assert [r["type"] for r in read_log(path)] == ["header"]
    log = StudyLog.reopen(path)
    log.append("note", text="after")
    log.close()
    lines = path.read_text().splitlines()
    assert [json.loads(line)["type"] for line in lines] == ["header", "note"]


def test_damage_before_the_end_names_the_file_and_line(tmp_path):
    path = tmp_path / "log.jsonl"
    log = StudyLog.create(path, {})
    log.append("note", text="a")
    log.close()
    lines = path.read_text().splitlines()
    path.write_text("\n".join([lines[0], "garbage", lines[1]]) + "\n")
    with pytest.raises(FileFormatError, match=r"log.jsonl:2: not a JSON record"):
        read_log(path)
    path.write_text('{"type":"note"}\n')
    with pytest.raises(FileFormatError, match=r"log.jsonl:1: not a peg-studio-study-log file"):
        read_log(path)


def test_a_log_in_use_is_refused_to_a_second_writer(tmp_path):
    path = tmp_path / "log.jsonl"
    first = StudyLog.create(path, {})
    with pytest.raises(PegError, match="in use by a study running right now"):
        StudyLog.reopen(path)
    first.close()
    StudyLog.reopen(path).close()
