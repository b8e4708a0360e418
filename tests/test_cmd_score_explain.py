"""`peg-studio score --explain`: the deciding comparison and moment of every spec."""

from __future__ import annotations

import json

from peg_studio.cli import main
from peg_studio.paths import EXAMPLES_DIR
from peg_studio.session import read_session
from peg_studio.stl import robustness
from peg_studio.tasks import load_task

BAD_CAR = next(EXAMPLES_DIR.glob("car-2d-synthetic_bad-*.pegs"))


def test_json_explains_every_spec_with_the_value_it_scores(capsys):
    assert main(["score", str(BAD_CAR), "--format", "json", "--explain"]) == 0
    (line,) = json.loads(capsys.readouterr().out)["sessions"]
    session = read_session(BAD_CAR)
    task = load_task(session.task_name)
    for spec in task.specs:
        explanation = line["specs"][spec.name]["explanation"]
        sample = explanation["sample"]
        atom_rho = robustness(explanation["atom"], session.signals, params=session.params)
        assert abs(atom_rho[sample]) == abs(line["specs"][spec.name]["rho"])
        assert explanation["time"] == sample * session.dt
    obstacles = line["specs"]["avoid_obstacles"]["explanation"]
    assert obstacles["text"].startswith("violated at ")
    assert set(obstacles["values"]) == {"d_obs"}


def test_table_says_under_each_session_why_each_spec_scores_so(capsys):
    assert main(["score", str(BAD_CAR), "--explain"]) == 0
    out = capsys.readouterr().out
    assert "      avoid_obstacles violated at " in out
    assert ": d_obs = " in out and " < 3" in out
    assert main(["score", str(BAD_CAR)]) == 0
    assert " violated at " not in capsys.readouterr().out


def test_explanations_come_from_the_reading_that_scored_the_session(capsys, monkeypatch):
    from peg_studio.session import reader

    reads = []
    regular_size = reader._regular_size  # once per file read, before its first byte

    def counted(path, descriptor):
        reads.append(path)
        return regular_size(path, descriptor)

    monkeypatch.setattr(reader, "_regular_size", counted)
    assert main(["score", str(BAD_CAR), "--format", "json", "--explain"]) == 0
    (line,) = json.loads(capsys.readouterr().out)["sessions"]
    assert all("explanation" in spec for spec in line["specs"].values())
    assert reads == [BAD_CAR]  # read once, for scoring and explaining both
