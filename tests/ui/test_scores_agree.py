"""The same sessions get the same scores and ranks from `peg-studio score`, `peg-studio learn`
and the studio's Home, Review and Graph scenes (one scoring function behind all of them)."""

import csv
import json
from pathlib import Path

import pytest
from session_helpers import record_grid_session

from peg_studio.cli import main
from peg_studio.paths import EXAMPLES_DIR
from peg_studio.ui.graph import GraphScene
from peg_studio.ui.home import HomeScene
from peg_studio.ui.review import ReviewScene


def _cli_json(capsys, *args):
    main(["score", *args, "--format", "json"])
    lines = json.loads(capsys.readouterr().out)["sessions"]
    return {Path(line["path"]).stem: (line["score"], line["rank"]) for line in lines}


def _same(found, expected):
    assert found.keys() == expected.keys()
    for name, (score, rank) in expected.items():
        assert found[name][0] == pytest.approx(score, rel=1e-5, abs=1e-9), name
        assert found[name][1] == rank, name


def test_the_cli_and_the_studio_scenes_score_and_rank_alike(studio, tmp_path, capsys):
    folder = tmp_path / "sessions" / "grid-5x5"  # where the studio looks for the task's takes
    for seed, bot in [(0, "good"), (1, "good"), (2, "careful"), (3, "bad"), (4, "bad")]:
        record_grid_session(folder, seed=seed, bot=bot, outcome=None)
    examples = sorted(EXAMPLES_DIR.glob("grid-5x5-*.pegs"))  # the studio lists them too
    paths = [str(folder), *map(str, examples)]

    manual = _cli_json(capsys, *paths)
    assert main(["learn", *paths, "--out", str(tmp_path / "learned")]) == 0
    capsys.readouterr()
    with open(tmp_path / "learned" / "scores.csv", newline="") as handle:
        learned = {
            Path(row["demo"]).stem: (float(row["score"]), int(row["rank"]))
            for row in csv.DictReader(handle)
        }
    assert len(manual) == len(learned) == 5 + len(examples)
    assert {rank for _, rank in manual.values()} != {1}  # the sessions do differ
    graph_file = str(tmp_path / "learned" / "graph.json")
    _same(_cli_json(capsys, *paths, "--graph", graph_file), learned)

    driver = studio("grid-5x5")
    driver.settle()
    home = driver.scene
    assert isinstance(home, HomeScene)
    _same({row["entry"].name: (row["score"], row["rank"]) for row in home.table.rows}, manual)
    driver.play([{"click": "home.review"}])
    driver.settle()
    review = driver.scene
    assert isinstance(review, ReviewScene)
    _same({row["entry"].name: (row["score"], row["rank"]) for row in review.table.rows}, manual)
    driver.play([{"click": "review.graph"}])
    driver.settle()
    graph = driver.scene
    assert isinstance(graph, GraphScene)
    rows = graph.result["rows"]
    _same({row["name"]: (row["score"], row["rank"]) for row in rows}, learned)
    assert {row["name"]: row["manual_rank"] for row in rows} == {
        name: rank for name, (_, rank) in manual.items()
    }
