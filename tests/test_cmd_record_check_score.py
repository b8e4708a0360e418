"""`peg-studio record`, `check` and `score` through the CLI, once in a subprocess."""

from __future__ import annotations

import csv
import io
import json
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import networkx as nx
import pytest

from peg_studio.cli import main
from peg_studio.learn.graph import save_graph
from peg_studio.paths import EXAMPLES_DIR, REPO_ROOT
from peg_studio.session import iter_session_paths, read_session
from peg_studio.tasks import load_task


def _record(capsys, *args: str) -> Path:
    assert main(["record", *args]) == 0
    return Path(capsys.readouterr().out.strip())


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """Two good and one bad grid-5x5 recording and a damaged file."""
    out = tmp_path_factory.mktemp("recorded")
    for bot, seed in (("good", 0), ("good", 1), ("bad", 0)):
        args = ["--task", "grid-5x5", "--input", f"bot:{bot}", "--seed", str(seed)]
        assert main(["record", *args, "--out", str(out)]) == 0
    (out / "damaged.pegs").write_text(
        '{"type": "header", "format": "peg-studio-session", "version": 2}\n'
    )
    return out


def test_record_from_a_bot_writes_a_labelled_session(capsys, tmp_path):
    path = _record(
        capsys, "--task", "grid-5x5", "--input", "bot:good", "--seed", "4", "--out", str(tmp_path)
    )
    session = read_session(path)
    assert path.parent == tmp_path and session.operator == "synthetic:good"
    assert session.input_device == "synthetic:good" and session.seed == 4
    assert session.outcome in ("goal_reached", "hard_violation") and session.steps > 0
    assert session.outcome == (
        "goal_reached" if session.signals["d_goal"][-1] == 0 else "hard_violation"
    )


def test_record_a_car_bot_up_to_max_steps(capsys, tmp_path):
    args = ["--task", "car-2d", "--input", "bot:good", "--out", str(tmp_path), "--max-steps", "15"]
    session = read_session(_record(capsys, *args))
    assert session.steps == 15 and session.outcome == "stopped"
    assert session.actions.shape == (15, 3) and session.dt == pytest.approx(0.1)
    assert {"steering", "throttle"} <= set(session.raw[0])


def test_record_a_script_with_pause_and_discard(capsys, tmp_path):
    script = tmp_path / "moves.json"
    moves = [
        {"move": "right"},
        {"move": "left", "buttons": ["pause"]},
        {"move": "right"},
        {"move": "right", "buttons": ["pause"]},
        {"move": "left"},
    ]
    script.write_text(json.dumps(moves))
    args = ["--task", "grid-5x5", "--input", f"script:{script}", "--seed", "2"]
    session = read_session(_record(capsys, *args, "--out", str(tmp_path / "a")))
    assert session.operator == "scripted" and session.input_device == "script:moves.json"
    assert session.steps == 3 and [p.step for p in session.pauses] == [2]
    assert session.pauses[0].resumed_at is not None and session.outcome == "stopped"
    script.write_text(json.dumps([{"move": "right"}, {"move": "left", "buttons": ["discard"]}]))
    discarded = read_session(_record(capsys, *args, "--out", str(tmp_path / "b")))
    assert discarded.outcome == "discarded" and discarded.steps == 1


def test_record_realtime_paces_at_the_env_rate(capsys, tmp_path, monkeypatch):
    # the recording's clock only moves when it sleeps, so the pacing is checked without waiting
    from peg_studio import recording

    now = [0.0]
    sleeps = []

    def sleep(seconds):
        sleeps.append(seconds)
        now[0] += seconds

    monkeypatch.setattr(recording, "time", SimpleNamespace(monotonic=lambda: now[0], sleep=sleep))
    args = ["--task", "car-2d", "--input", "bot:good", "--out", str(tmp_path), "--max-steps", "4"]
    _record(capsys, *args)
    assert sleeps == []
    _record(capsys, *args, "--realtime")
    step_seconds = load_task("car-2d").make_env().unwrapped.step_seconds
    assert sleeps == pytest.approx([step_seconds] * 4)


def test_record_refuses_interactive_inputs(capsys, tmp_path):
    assert (
        main(["record", "--task", "grid-5x5", "--input", "keyboard", "--out", str(tmp_path)]) == 1
    )
    assert "record is headless" in capsys.readouterr().err
    assert main(["record", "--task", "grid-5x5", "--out", str(tmp_path)]) == 2


@pytest.mark.parametrize(
    ("option", "value"),
    [("--seed", "-1"), ("--seed", "1.5"), ("--seed", "x"), ("--max-steps", "-3")],
)
def test_record_seeds_and_step_counts_below_zero_are_usage_errors(capsys, tmp_path, option, value):
    args = ["--task", "grid-5x5", "--input", "bot:good", option, value, "--out", str(tmp_path)]
    assert main(["record", *args]) == 2
    assert f"{option}: expected a whole number >= 0, got {value!r}" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_score_needs_at_least_one_worker(capsys):
    assert main(["score", str(EXAMPLES_DIR), "--workers", "0"]) == 2
    assert "--workers: expected a whole number >= 1, got '0'" in capsys.readouterr().err


def test_check_reports_one_line_per_problem(capsys, folder, tmp_path):
    assert main(["check", str(folder)]) == 1
    out, err = capsys.readouterr()
    assert out.splitlines() == [
        f"error: {folder / 'damaged.pegs'}:1: header record lacks the field 'app_version'"
    ]
    assert "checked 4 session files: 1 unreadable or damaged, 0 warnings" in err
    good = next(p for p in iter_session_paths([folder]) if "good" in p.name)
    torn = tmp_path / "torn.pegs"
    torn.write_bytes(good.read_bytes()[:-10])
    assert main(["check", str(good), str(torn)]) == 0
    out, _ = capsys.readouterr()
    assert out.startswith(f"warning: {torn}: truncated: the recording stopped without its footer")
    assert main(["check", "--recover", str(torn)]) == 0
    assert capsys.readouterr().out.startswith(f"recovered: {torn}: ")
    assert read_session(torn).outcome == "recovered"


def test_score_json_has_the_documented_shape(capsys, folder):
    assert main(["score", str(folder), "--format", "json"]) == 1
    result = json.loads(capsys.readouterr().out)
    assert set(result) == {"sessions", "errors"}
    assert [e["path"] for e in result["errors"]] == [str(folder / "damaged.pegs")]
    assert len(result["sessions"]) == 3
    for line in result["sessions"]:
        assert set(line) == {
            "path",
            "task",
            "steps",
            "truncated",
            "specs",
            "score",
            "weighting",
            "rank",
        }
        assert line["weighting"] == "manual DAG"
        assert set(line["specs"]) == {"avoid_obstacles", "reach_goal", "reach_goal_fast"}
        for spec in line["specs"].values():
            assert set(spec) == {"rho", "z", "satisfied"} and spec["satisfied"] == (
                spec["rho"] >= 0
            )
    bad = next(line for line in result["sessions"] if "bad" in line["path"])
    assert bad["rank"] == 3 and not bad["specs"]["avoid_obstacles"]["satisfied"]


def test_score_table_csv_graph_and_workers(capsys, folder, tmp_path):
    session_files = [str(p) for p in iter_session_paths([folder]) if p.name != "damaged.pegs"]
    assert main(["score", *session_files]) == 0
    table = capsys.readouterr().out
    assert "grid-5x5: 3 sessions; weights (manual DAG) avoid_obstacles 0.665" in table
    assert "-1.000!" in table
    assert main(["score", *session_files, "--format", "csv"]) == 0
    rows = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    assert len(rows) == 3 and {"reach_goal.rho", "score", "rank"} <= set(rows[0])
    graph_file = save_graph(
        nx.DiGraph([("reach_goal_fast", "reach_goal"), ("reach_goal", "avoid_obstacles")]),
        tmp_path / "graph.json",
    )
    assert main(["score", *session_files, "--graph", str(graph_file), "--format", "json"]) == 0
    with_graph = json.loads(capsys.readouterr().out)
    assert main(["score", *session_files, "--format", "json", "--workers", "2"]) == 0
    pooled = json.loads(capsys.readouterr().out)
    assert main(["score", *session_files, "--format", "json"]) == 0
    single = json.loads(capsys.readouterr().out)
    assert pooled == single and with_graph != single
    assert main(["score", str(tmp_path / "empty")]) == 1
    assert "no such file" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main(["score", str(tmp_path / "empty")]) == 0
    assert "no sessions to score" in capsys.readouterr().err
    assert main(["score", *session_files, "--graph", str(tmp_path / "nope.json")]) == 1
    assert "cannot read graph file" in capsys.readouterr().err


def test_score_in_a_subprocess(folder):
    result = subprocess.run(
        [sys.executable, "-m", "peg_studio", "score", str(folder), "--format", "json"],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
    )
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert len(json.loads(result.stdout)["sessions"]) == 3


def test_hostile_session_names_neither_forge_table_lines_nor_run_in_a_spreadsheet(
    capsys, folder, tmp_path, monkeypatch
):
    """A shared folder's file names are chosen by whoever made them."""
    good = next(p for p in sorted(folder.glob("*.pegs")) if "good" in p.name)
    hostile = tmp_path / "hostile"
    hostile.mkdir()
    forged = hostile / "a\n   1  +1.0000     9  +9.000  forged.pegs"
    formula = hostile / "=HYPERLINK(evil)-1.pegs"
    for target in (forged, formula):
        target.write_bytes(good.read_bytes())
    assert main(["score", str(hostile), "--task", "grid-5x5"]) == 0
    table = capsys.readouterr().out.splitlines()
    assert not any(line.lstrip().startswith("1  +1.0000     9") for line in table)
    assert any("a\\n   1  +1.0000" in line for line in table)  # shown, escaped, on its row
    monkeypatch.chdir(hostile)
    assert main(["score", formula.name, "--task", "grid-5x5", "--format", "csv"]) == 0
    (row,) = csv.DictReader(io.StringIO(capsys.readouterr().out))
    assert row["path"] == "'=HYPERLINK(evil)-1.pegs"  # shown as text, never run as a formula
    assert main(["learn", formula.name, "--task", "grid-5x5", "--out", "out"]) == 0
    capsys.readouterr()
    with open(hostile / "out" / "scores.csv", newline="", encoding="utf-8") as handle:
        (scored,) = csv.DictReader(handle)
    assert scored["demo"].startswith("'=HYPERLINK")
