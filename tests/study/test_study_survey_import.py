"""An online questionnaire tool's CSV export of a rating survey, into the ratings format."""

from __future__ import annotations

import csv
import shutil

import pytest

from peg_studio.cli import main
from peg_studio.errors import FileFormatError
from peg_studio.learn.ratings import read_ratings
from peg_studio.paths import EXAMPLES_DIR
from peg_studio.study.survey_import import SurveyColumns, import_survey_csv

SPECS = ("avoid_obstacles", "stay_in_workspace", "reach_goal")


def _export(tmp_path, rows, ranked=False):
    """A tool's export: metadata columns, two batches of two drives, an attention check."""
    demos = sorted(EXAMPLES_DIR.glob("car-2d-paper-*.pegs"))
    (tmp_path / "demonstrations").mkdir()
    for demo in demos:
        shutil.copy(demo, tmp_path / "demonstrations" / demo.name)
    batches = {"b1": demos[:2], "b2": demos[2:]}
    header = ["ResponseId", "StartDate", "check"]
    for batch, members in batches.items():
        for demo in members:
            header += [f"{batch}|demonstrations/{demo.name}|{spec}" for spec in SPECS]
        header.append(f"{batch}|overall")
        header += (
            [f"{batch}|priority|{spec}" for spec in SPECS] if ranked else [f"{batch}|priority"]
        )
    path = tmp_path / "qualtrics.csv"
    with open(path, "w", newline="", encoding="utf-8-sig") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        for rater, check, score in rows:
            cells = [rater, "2026-12-17 10:00", str(check)]
            for _batch in batches:
                cells += [str(score)] * 6 + ["2"]
                cells += (
                    ["2", "1", "3"] if ranked else ["stay_in_workspace>avoid_obstacles>reach_goal"]
                )
            writer.writerow(cells)
    return path


@pytest.mark.parametrize("ranked", [False, True])
def test_the_tools_export_becomes_a_ratings_file_that_learn_reads(tmp_path, capsys, ranked):
    path = _export(tmp_path, [("R_1", 2, 4), ("R_2", 2, 5), ("R_3", 5, 1)], ranked=ranked)
    out = tmp_path / "ratings.csv"
    argv = ["study", "import-ratings", str(path), "--out", str(out), "--rater-column", "ResponseId"]
    assert main([*argv, "--attention-column", "check", "--attention-answer", "2"]) == 0
    assert "12 ratings by 3 raters" in capsys.readouterr().out
    ratings = read_ratings(out)
    assert ratings.criteria == SPECS and len(ratings.demos) == 12
    assert ratings.careless_raters() == ("R_3",)
    assert set(ratings.survey["priority"]) == {
        ("stay_in_workspace", "avoid_obstacles", "reach_goal")
    }
    assert main(["learn", "--ratings", str(out), "--out", str(tmp_path / "learned")]) == 0
    printed = capsys.readouterr().out
    assert "batch b1 (2 raters)" in printed and "batch b2 (2 raters)" in printed
    assert (tmp_path / "learned" / "graph-batch-b2-stl.json").is_file()


def test_a_bad_answer_names_the_file_line_and_column(tmp_path):
    path = _export(tmp_path, [("R_1", 2, 4), ("R_2", 2, 7)])
    with pytest.raises(
        FileFormatError,
        match=r"qualtrics.csv:3: column 'b1\|demonstrations/.*\|avoid_obstacles': '7' is not a "
        r"whole number in 1..5; export the tool's numeric values",
    ):
        import_survey_csv(path, SurveyColumns(rater="ResponseId"))
    with pytest.raises(
        FileFormatError,
        match=r"qualtrics.csv:1: no column 'rater' for the rater's id; name it with --rater-column",
    ):
        import_survey_csv(path)
