"""`peg-studio learn`: graphs, scores and ranking from sessions or ratings, through the CLI."""

import csv
import subprocess
import sys

import pytest
from session_helpers import record_grid_session

from peg_studio.cli import main
from peg_studio.learn.graph import load_graph
from peg_studio.learn.ratings import JIGSAWS_CRITERIA
from peg_studio.paths import EXAMPLES_DIR
from peg_studio.session import SessionRecorder
from peg_studio.tasks import load_task
from peg_studio.worlds import world_of

META = (
    "Knot_Tying_E001\tE\t27\t4\t5\t5\t4\t4\t5\n"
    "Knot_Tying_E002\tE\t27\t3\t4\t5\t5\t5\t5\n"
    "Knot_Tying_N001\tN\t13\t2\t2\t2\t2\t2\t3\n"
    "Knot_Tying_N002\tN\t12\t3\t2\t1\t2\t2\t2\n"
    "Knot_Tying_I001\tI\t18\t3\t3\t3\t3\t3\t3\n"
    "Knot_Tying_I002\tI\t18\t3\t3\t3\t3\t3\t3\n"
)


def read_scores(path):
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.fixture
def meta_file(tmp_path):
    path = tmp_path / "meta_file_Knot_Tying.txt"
    path.write_text(META)
    return path


@pytest.fixture(scope="module")
def grid_sessions(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sessions")
    for seed, bot in [(0, "good"), (1, "good"), (3, "bad")]:
        record_grid_session(folder / "kept", seed=seed, bot=bot, outcome=None)
    record_grid_session(folder / "kept", seed=5, bot="good", outcome="discarded")
    return folder / "kept"


def test_learn_from_jigsaws_ratings_writes_every_group(meta_file, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["learn", "--ratings", str(meta_file), "--out", str(out)]) == 0
    for stem in ("graph", "graph-E", "graph-N", "graph-I"):
        assert (out / f"{stem}.png").read_bytes()[:4] == b"\x89PNG"
        assert tuple(load_graph(out / f"{stem}.json").nodes) == JIGSAWS_CRITERIA
    # overall sums TR 18 < SNH = TM = FO = P 19 < Q 21 (see tests/learn/test_ratings.py)
    overall = load_graph(out / "graph.json")
    assert overall.nodes["Q"]["raw_weight"] == 6 and overall.nodes["TR"]["raw_weight"] == 1
    assert load_graph(out / "graph-I.json").number_of_edges() == 0
    assert load_graph(out / "graph-E.json").graph["group"] == "E"
    assert overall.graph["ratings"] == meta_file.name
    rows = read_scores(out / "scores.csv")
    # E002 beats E001 (it trades TR and SNH for FO and P, and TR weighs least);
    # I001 and I002 tie; N001 beats N002 (it trades TM and Q for TR).
    assert [(r["rank"], r["demo"], r["group"]) for r in rows] == [
        ("1", "Knot_Tying_E002", "E"),
        ("2", "Knot_Tying_E001", "E"),
        ("3", "Knot_Tying_I001", "I"),
        ("3", "Knot_Tying_I002", "I"),
        ("5", "Knot_Tying_N001", "N"),
        ("6", "Knot_Tying_N002", "N"),
    ]
    assert list(rows[0])[4:] == list(JIGSAWS_CRITERIA)
    assert float(rows[0]["TM"]) == 1.0  # rating 5 maps to 1
    printed = capsys.readouterr().out
    assert "group E: TR " in printed
    assert "   1    " in printed and "Knot_Tying_E002  [E]" in printed


def test_learn_from_sessions(grid_sessions, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["learn", str(grid_sessions), "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "discarded" in captured.err
    graph = load_graph(out / "graph.json")
    assert list(graph.nodes) == ["avoid_obstacles", "reach_goal", "reach_goal_fast"]
    assert graph.nodes["avoid_obstacles"]["hard"] is True
    assert graph.graph["task"] == "grid-5x5"
    rows = read_scores(out / "scores.csv")
    assert len(rows) == 3
    assert "synthetic_bad" in rows[-1]["demo"] and rows[-1]["rank"] == "3"
    assert float(rows[0]["score"]) > float(rows[-1]["score"])
    assert "rank" in captured.out and "weights: avoid_obstacles" in captured.out


def test_votes_and_hard_above_soft_on_sessions(grid_sessions, tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["learn", str(grid_sessions), "--task", "grid-5x5", "--aggregate", "votes"]
    assert main([*argv, "--hard-above-soft", "--out", str(out)]) == 0
    graph = load_graph(out / "graph.json")
    assert graph.graph["aggregate"] == "votes"
    assert graph.has_edge("avoid_obstacles", "reach_goal")
    assert graph.has_edge("avoid_obstacles", "reach_goal_fast")
    assert graph.nodes["avoid_obstacles"]["raw_weight"] == 3


def test_bad_session_is_reported_and_the_rest_learned(grid_sessions, tmp_path, capsys):
    broken = tmp_path / "broken.pegs"
    broken.write_text("not a session\n")
    out = tmp_path / "out"
    assert main(["learn", str(grid_sessions), str(broken), "--out", str(out)]) == 1
    assert str(broken) in capsys.readouterr().err
    assert len(read_scores(out / "scores.csv")) == 3


def record_session(out_dir, task_name, bot, seed):
    task = load_task(task_name)
    env = task.make_env()
    recorder = SessionRecorder.create(
        out_dir, task=task, env=env, seed=seed, operator=f"synthetic:{bot}", input_device="bot"
    )
    demonstrator = world_of(task).make_demonstrator(bot, env, seed)
    demonstrator.reset(recorder.last_observation, recorder.last_info)
    while not recorder.episode_over:
        intent = demonstrator.act(recorder.last_observation, recorder.last_info)
        recorder.step(demonstrator.to_action(intent))
    return recorder.close()


def test_sessions_of_several_tasks_need_a_task(grid_sessions, tmp_path, capsys):
    other = record_session(tmp_path / "other", "grid-8x8", "bad", seed=0)
    argv = ["learn", str(grid_sessions), str(other.path), "--out", str(tmp_path / "out")]
    assert main(argv) == 1
    assert "several tasks (grid-5x5, grid-8x8)" in capsys.readouterr().err
    # scored against one task, they are learned together
    assert main([*argv[:-2], "--task", "grid-8x8", "--out", str(tmp_path / "together")]) == 0
    assert len(read_scores(tmp_path / "together" / "scores.csv")) == 4


def test_no_readable_session(tmp_path, capsys):
    broken = tmp_path / "broken.pegs"
    broken.write_text("")
    assert main(["learn", str(broken), "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert str(broken) in err and "nothing to learn from" in err


def test_unwritable_output_is_one_clear_error(meta_file, tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert main(["learn", "--ratings", str(meta_file), "--out", str(blocker / "out")]) == 1
    err = capsys.readouterr().err
    assert "cannot write" in err and "choose another --out" in err
    assert "Traceback" not in err


def test_malformed_ratings_name_file_and_line(tmp_path, capsys):
    path = tmp_path / "meta_file_Suturing.txt"
    path.write_text("Suturing_B001\tE\t29\t5\t5\t5\t5\t5\t5\n")
    assert main(["learn", "--ratings", str(path), "--out", str(tmp_path / "out")]) == 1
    assert f"{path}:1: GRS 29 is not the sum" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv",
    [
        ["learn", "--out", "somewhere"],
        ["learn", "a.pegs", "--ratings", "r.csv", "--out", "somewhere"],
        ["learn", "--ratings", "r.csv", "--task", "grid-5x5", "--out", "somewhere"],
        ["learn", "a.pegs"],
        ["learn", "a.pegs", "--aggregate", "mean", "--out", "somewhere"],
    ],
)
def test_usage_errors_exit_2(argv, capsys):
    assert main(argv) == 2


def test_learn_in_a_subprocess(meta_file, tmp_path):
    out = tmp_path / "out"
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "peg_studio",
            "learn",
            "--ratings",
            str(meta_file),
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    assert "Knot_Tying_E002" in result.stdout
    assert (out / "graph.json").exists() and (out / "scores.csv").exists()


@pytest.mark.parametrize("task", ["grid-5x5", "grid-8x8", "grid-15x15", "car-2d"])
def test_learn_from_the_bundled_examples(task, tmp_path, capsys):
    sessions = sorted(EXAMPLES_DIR.glob(f"{task}-synthetic_*.pegs"))
    assert len(sessions) >= 3, "the bundled examples should hold good and bad takes of every task"
    out = tmp_path / task
    assert main(["learn", *map(str, sessions), "--out", str(out)]) == 0
    graph = load_graph(out / "graph.json")
    assert [graph.nodes[n]["hard"] for n in graph] == [s.hard for s in load_task(task).specs]
    rows = read_scores(out / "scores.csv")
    assert len(rows) == len(sessions)
    # The deliberately bad demonstrator violates a hard spec; every session that kept all
    # hard specs (z >= 0) must rank above it. (A "good" one may have slipped into an obstacle.)
    hard = [spec.name for spec in load_task(task).specs if spec.hard]
    safe = [int(r["rank"]) for r in rows if all(float(r[name]) >= 0 for name in hard)]
    bad = [int(r["rank"]) for r in rows if "synthetic_bad" in r["demo"]]
    assert safe and bad and max(safe) < min(bad), rows
