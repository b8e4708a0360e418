"""A synthetic rating survey end to end: raters rate batches, the export's ratings file goes
through `learn --ratings`: a graph per batch, PeGLearn's from STL beside it, both orderings."""

from __future__ import annotations

import csv
import json

import pytest

from peg_studio.cli import main
from peg_studio.learn.raters import rater
from peg_studio.learn.ratings import read_ratings
from peg_studio.study.participant import ParticipantRun
from peg_studio.study.pilot import run_pilot
from peg_studio.study.protocol import load_study

SURVEY = """\
id = "drives-survey"
title = "Rate the drives"
[[blocks]]
kind = "rating"
name = "rate"
task = "car-2d-paper"
demonstrations = ["data/participants/D01/session-1/sessions/car-2d-paper-*.pegs"]
[blocks.attention_check]
question = "Answer 4 here."
answer = 4
"""
RATERS = ("R01", "R02", "R03", "R04")


@pytest.fixture(scope="module")
def survey(tmp_path_factory):
    """The eight recorded drives of one pilot participant of the car study, rated by four
    synthetic raters, R03 careless; exported."""
    root = tmp_path_factory.mktemp("survey")
    data = root / "data"
    car = load_study("car")
    run = ParticipantRun.begin(car, data, "D01")
    run_pilot(run, "bot:noisy", say=lambda _: None)
    run.close()
    path = root / "survey.toml"
    path.write_text(SURVEY)
    study = load_study(path)
    assert [len(batch) for batch in study.blocks[0].batches()] == [5, 3]
    for name in RATERS:
        careless = name == "R03"
        run = ParticipantRun.begin(study, data, name)
        run_pilot(
            run,
            "bot:good",
            rater_for=lambda n, c=careless: rater(seed=n, noise=0.3, attention_fail=float(c)),
            say=lambda _: None,
        )
        run.close()
    out = root / "export"
    assert main(["study", "export", str(path), "--data", str(data), "--out", str(out)]) == 0
    return study, out


def test_the_ratings_file_has_a_row_per_rater_and_demonstration(survey):
    study, out = survey
    ratings = read_ratings(out / "ratings.csv")
    assert ratings.criteria == study.blocks[0].task.spec_names
    assert len(ratings.demos) == len(RATERS) * 8
    assert set(ratings.survey["rater"]) == set(RATERS)
    assert set(ratings.survey["batch"]) == {"rate-1", "rate-2"}
    assert ratings.careless_raters() == ("R03",)
    assert len(ratings.attentive().demos) == 3 * 8
    assert all((out / demo).is_file() for demo in ratings.demos)
    assert all(len(order) == 3 for order in ratings.survey["priority"])
    assert {o for o in ratings.survey["overall"]} <= {1, 2, 3}


def test_learn_on_a_survey_gives_a_graph_per_batch_beside_peglearns_and_the_orderings(
    survey, tmp_path, capsys
):
    study, out = survey
    result = tmp_path / "learned"
    assert main(["learn", "--ratings", str(out / "ratings.csv"), "--out", str(result)]) == 0
    printed = capsys.readouterr().out
    assert (
        "left out 1 careless rater (failed the attention check; kept in the file): R03" in printed
    )
    for batch in ("rate-1", "rate-2"):
        for stem in (f"graph-batch-{batch}", f"graph-batch-{batch}-stl"):
            assert (result / f"{stem}.png").stat().st_size > 0
            graph = json.loads((result / f"{stem}.json").read_text())
            assert {node["id"] for node in graph["nodes"]} == set(study.blocks[0].task.spec_names)
        assert f"batch {batch} (3 raters): raters " in printed
    with open(result / "orderings.csv", newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 2 * 3
    for row in rows:
        assert row["raters"] == "3"
        assert 0 <= float(row["raters_mean"]) <= 3 and float(row["raters_sd"]) >= 0
        assert 0 <= float(row["peglearn_stl"]) <= 3
    assert (result / "orderings.png").stat().st_size > 0
