"""Export a piloted study, check the dataset, learn and train from it without practice and
excluded trials unless told."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from peg_studio.cli import main
from peg_studio.errors import ConfigError
from peg_studio.study.export import MANIFEST_COLUMNS, check_dataset, dataset_sessions
from peg_studio.study.participant import ParticipantRun
from peg_studio.study.pilot import run_pilot
from peg_studio.study.protocol import load_study

ONE_GRID = """\
id = "one-grid"
title = "One grid"
[[blocks]]
name = "small"
task = "grid-5x5"
input = "mouse"
practice = 1
trials = 3
[blocks.questionnaire]
[[blocks.questionnaire.items]]
id = "easy"
text = "It was easy."
"""


def _csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def _manifest(folder: Path) -> list[dict[str, str]]:
    return _csv(folder / "manifest.csv")


@pytest.fixture
def exported(tmp_path):
    """Two participants of a one-block grid study; P01's second trial excluded, noted."""
    path = tmp_path / "one-grid.toml"
    path.write_text(ONE_GRID)
    study = load_study(path)
    data = tmp_path / "data"
    for participant in ("P01", "P02"):
        run = ParticipantRun.begin(study, data, participant)
        run_pilot(run, "bot:good", say=lambda _: None)
        if participant == "P01":
            second = run.log.of_type("trial_ended")[2]["file"]
            run.note(second, "the participant looked away")
            run.exclude(second, "distracted by a phone call")
            with pytest.raises(Exception, match="say why"):
                run.exclude(second, " ")
        run.close()
    out = tmp_path / "export"
    assert main(["study", "export", str(path), "--data", str(data), "--out", str(out)]) == 0
    return study, out


def test_the_manifest_has_a_row_per_trial_with_every_column(exported, capsys):
    _study, out = exported
    rows = _manifest(out)
    assert tuple(rows[0]) == MANIFEST_COLUMNS
    assert len(rows) == 2 * 4
    assert [r["practice"] for r in rows[:4]] == ["true", "false", "false", "false"]
    excluded = [r for r in rows if r["excluded"] == "true"]
    assert len(excluded) == 1 and excluded[0]["participant"] == "P01"
    assert excluded[0]["exclusion_reason"] == "distracted by a phone call"
    assert excluded[0]["notes"] == "the participant looked away" and excluded[0]["trial"] == "2"
    counted = [r for r in rows if r["practice"] == "false" and r["excluded"] == "false"]
    assert all(r["score"] for r in counted) and not any(r["score"] for r in excluded)
    assert all(r["input_device"] == "synthetic:good" and r["task"] == "grid-5x5" for r in rows)
    assert (out / "study" / "one-grid.toml").read_text() == ONE_GRID
    assert (out / "tasks" / "grid-5x5.toml").is_file()
    answers = _csv(out / "questionnaires.csv")
    assert [(a["participant"], a["item"]) for a in answers] == [("P01", "easy"), ("P02", "easy")]
    readme = (out / "README.md").read_text()
    assert all(f"| {column} |" in readme for column in MANIFEST_COLUMNS)
    logs = sorted(p.name for p in (out / "logs").iterdir())
    assert logs == ["P01-session-1.jsonl", "P02-session-1.jsonl"]
    assert json.loads((out / "logs" / logs[0]).read_text().splitlines()[0])["type"] == "header"


def test_check_finds_a_whole_dataset_whole_and_names_every_damage(exported, capsys):
    _, out = exported
    assert main(["check", "--quiet", str(out)]) == 0
    assert f"checked dataset {out}: whole" in capsys.readouterr().err
    assert check_dataset(out) == []
    first = _manifest(out)[0]["file"]
    (out / first).write_bytes((out / first).read_bytes() + b"\n")
    (out / "stray.txt").write_text("x")
    (out / "README.md").unlink()
    problems = check_dataset(out)
    assert any(first in p and "sha256 is not the one listed" in p for p in problems)
    assert any("stray.txt: not listed in SHA256SUMS" in p for p in problems)
    assert any("README.md: listed in SHA256SUMS but missing" in p for p in problems)
    assert main(["check", "--quiet", str(out)]) == 1


def test_an_export_goes_into_a_new_folder_only(exported, tmp_path):
    study, out = exported
    with pytest.raises(ConfigError, match="is not an empty folder; export into a new folder"):
        from peg_studio.study.export import export_study

        export_study(study, tmp_path / "data", out)


def test_learning_and_training_leave_out_practice_and_excluded_trials_unless_told(
    exported, tmp_path, capsys
):
    _, out = exported
    rows = _manifest(out)
    counted = [str(out / r["file"]) for r in rows if r["practice"] == r["excluded"] == "false"]
    assert dataset_sessions([out]) == counted
    assert len(dataset_sessions([out], include_practice=True, include_excluded=True)) == 8
    assert len(dataset_sessions([out], include_practice=True)) == 7
    assert main(["learn", str(out), "--out", str(tmp_path / "graph")]) == 0
    scores = _csv(tmp_path / "graph" / "scores.csv")
    assert sorted(r["demo"] for r in scores) == sorted(counted)
    argv = ["train", str(out), "--out", str(tmp_path / "policy"), "--episodes", "20"]
    assert main([*argv, "--include-excluded"]) == 0
    assert "trained Double-Q on 6 sessions" in capsys.readouterr().out
    assert main(["learn", str(out), "--ratings", "x.csv", "--include-practice", "--out", "o"]) == 2
