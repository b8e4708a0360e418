"""The highway study at a small size: the survey's comparison, and the command that runs it."""

import json

from peg_studio.cli import main
from peg_studio.experiments.highway import run_highway_experiment
from peg_studio.session import iter_session_paths


def test_the_survey_rates_every_batch_and_raters_and_peglearn_rank_the_specs(tmp_path):
    result = run_highway_experiment(batches=2, raters=12, seed=1, learn=False, out_dir=tmp_path)
    survey = result["survey"]
    assert survey["batches"] == 2 and survey["per_batch"] == 5 and survey["raters"] == 12
    assert len(list(iter_session_paths([tmp_path / "sessions"]))) == 10  # kept, readable
    for key in ("raters_weights", "peglearn_weights"):
        weights = survey[key]
        assert len(weights) == 2 and all(len(row) == 3 for row in weights)
        assert all(abs(sum(row) - 3.0) < 1e-9 for row in weights)  # each spec: weight x 3
    details = survey["batch_details"][0]
    assert details["demonstrators"] == ["good", "noisy", "tailgater", "weaver", "speeder"]
    ratings = details["mean_ratings"]
    # the tailgater is rated worst on distance, the speeder on speed, the weaver on the lane
    names = details["demonstrators"]
    spec = {name: j for j, name in enumerate(survey["specs"])}
    for driver, broken in (
        ("tailgater", "safe_distance"),
        ("speeder", "speed_limit"),
        ("weaver", "lane_centre"),
    ):
        column = [row[spec[broken]] for row in ratings]
        assert min(range(len(names)), key=column.__getitem__) == names.index(driver)


def test_peg_studio_experiment_highway_survey_only_writes_its_report(tmp_path, capsys):
    stem = tmp_path / "highway"
    code = main(
        [
            "experiment",
            "highway",
            "--batches",
            "1",
            "--raters",
            "5",
            "--survey-only",
            "--report",
            str(stem),
            "--json",
            str(tmp_path / "result.json"),
        ]
    )
    assert code == 0
    out = capsys.readouterr().out
    assert "lane_centre: raters" in out and "PeGLearn" in out
    assert stem.with_suffix(".png").stat().st_size > 0
    assert "| safe_distance |" in stem.with_suffix(".md").read_text()
    assert json.loads((tmp_path / "result.json").read_text())["survey"]["raters"] == 5
