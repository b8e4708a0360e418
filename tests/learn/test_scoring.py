"""Scoring sessions: rho, z, satisfied, weights, score and rank; batch re-scoring of files."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
from session_helpers import record_grid_session

from peg_studio import stl
from peg_studio.errors import Cancelled, ConfigError
from peg_studio.learn import scoring
from peg_studio.learn.graph import learn_graph, manual_graph, node_weights
from peg_studio.learn.scoring import graph_scores, score_paths
from peg_studio.paths import TASKS_DIR
from peg_studio.session import read_session
from peg_studio.tasks import load_task
from peg_studio.worlds import world_of


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """Three careful and two bad grid-5x5 demonstrations, closed with derived outcomes."""
    folder = tmp_path_factory.mktemp("sessions")
    good = [record_grid_session(folder, seed=seed, bot="good", outcome=None) for seed in (0, 1, 2)]
    bad = [record_grid_session(folder, seed=seed, bot="bad", outcome=None) for seed in (0, 1)]
    return folder, good, bad


def test_scores_follow_the_definitions(recorded):
    _, good, bad = recorded
    task = load_task("grid-5x5")
    sessions = good + bad
    table = graph_scores(sessions, task, "manual")
    assert table.spec_names == task.spec_names and table.task == "grid-5x5"
    for i, session in enumerate(sessions):
        for j, spec in enumerate(task.specs):
            expected = stl.robustness(spec.formula, session.signals, params=session.params)[0]
            assert table.rho[i, j] == expected
    assert np.allclose(table.z, np.tanh(table.rho / [s.scale for s in task.specs]))
    assert np.array_equal(table.satisfied, table.rho >= 0)
    assert sorted(table.graph.edges) == sorted(task.manual_dag) and not table.dropped_edges
    weights = node_weights(manual_graph(task.spec_names, task.manual_dag), task.spec_names)
    assert np.allclose(table.weights, weights) and np.isclose(table.weights.sum(), 1)
    assert np.allclose(table.scores, table.z @ weights)
    best = int(np.argmax(table.scores))
    assert table.ranks[best] == 1 and table.ranks.max() <= len(sessions)
    assert all(table.ranks[len(good) + k] > 1 for k in range(len(bad)))
    assert not table.satisfied[len(good) :, 0].any()
    assert all(session.outcome == "hard_violation" for session in bad)


def test_a_given_graph_is_used_as_is_and_the_manual_one_is_uniform_without_a_dag(recorded):
    _, good, _ = recorded
    task = load_task("grid-5x5")
    chain = nx.DiGraph([("reach_goal_fast", "reach_goal"), ("reach_goal", "avoid_obstacles")])
    table = graph_scores(good, task, chain)
    assert table.graph is chain
    assert table.weights[2] > table.weights[1] > table.weights[0]
    assert np.allclose(table.scores, table.z @ table.weights)
    no_dag = dataclasses.replace(task, manual_dag=())
    uniform = graph_scores(good, no_dag, "manual")
    assert np.allclose(uniform.weights, 1 / 3) and not list(uniform.graph.edges)


def test_the_learned_graph_is_peglearns_on_the_sessions_z(recorded):
    _, good, bad = recorded
    task = load_task("grid-5x5")
    sessions = good + bad
    hard = [s.hard for s in task.specs]
    table = graph_scores(sessions, task)
    learned = learn_graph(table.z, task.spec_names, hard=hard).graph
    assert sorted(table.graph.edges) == sorted(learned.edges) and table.graph.edges
    assert np.allclose(table.weights, node_weights(learned, task.spec_names))
    assert np.allclose(table.scores, table.z @ table.weights)
    for aggregate, hard_above_soft in (("votes", False), ("sum", True)):
        options = {"aggregate": aggregate, "hard_above_soft": hard_above_soft}
        expected = learn_graph(table.z, task.spec_names, hard=hard, **options)
        other = graph_scores(sessions, task, **options)
        assert sorted(other.graph.edges) == sorted(expected.graph.edges)
        assert other.dropped_edges == expected.dropped_edges


def test_a_robustness_matrix_scores_as_its_sessions_do(recorded):
    _, good, bad = recorded
    task = load_task("grid-5x5")
    from_sessions = graph_scores(good + bad, task)
    from_rho = graph_scores(from_sessions.rho, task)
    for name in ("rho", "z", "weights", "scores", "ranks"):
        assert np.array_equal(getattr(from_rho, name), getattr(from_sessions, name)), name


def test_ties_share_a_rank(recorded):
    _, good, bad = recorded
    task = load_task("grid-5x5")
    table = graph_scores([good[0], bad[0], good[0]], task, "manual")
    assert table.scores[0] == table.scores[2] > table.scores[1]
    assert table.ranks.tolist() == [1, 3, 1]
    nobody = graph_scores(np.zeros((0, len(task.specs))), task, "manual")
    assert nobody.scores.shape == nobody.ranks.shape == (0,)


def test_a_performance_graph_must_weigh_every_spec_of_the_task(recorded):
    _, good, _ = recorded
    task = load_task("grid-5x5")
    with pytest.raises(ConfigError, match="'learned' or 'manual'"):
        graph_scores(good, task, "expert")
    with pytest.raises(ConfigError, match="no node for specs"):
        graph_scores(good, task, nx.DiGraph([("reach_goal", "avoid_obstacles")]))
    with pytest.raises(ConfigError, match=r"one column per spec \(3\), got shape \(3,\)"):
        graph_scores(np.zeros(3), task)


def test_batch_scoring_reports_bad_files_and_scores_the_rest(recorded, tmp_path):
    folder, good, bad = recorded
    broken = tmp_path / "broken.pegs"
    broken.write_text("not a session\n")
    result = score_paths([folder, broken, tmp_path / "missing.pegs"])
    assert [e.path for e in result.errors] == [str(broken), str(tmp_path / "missing.pegs")]
    assert "not a PeG Studio session" in result.errors[0].error
    assert "no such file" in result.errors[1].error
    assert len(result.sessions) == len(good) + len(bad)
    table = graph_scores(
        [read_session(s.path) for s in result.sessions], load_task("grid-5x5"), "manual"
    )
    for line, score, rank in zip(result.sessions, table.scores, table.ranks, strict=True):
        assert line.score == score and line.rank == rank and line.task == "grid-5x5"
        assert line.steps == read_session(line.path).steps and not line.truncated
        assert line.weighting == table.weighting == "manual DAG"
    as_json = result.as_json()
    assert set(as_json) == {"sessions", "errors"}
    assert set(as_json["sessions"][0]) == {
        "path",
        "task",
        "steps",
        "truncated",
        "specs",
        "score",
        "weighting",
        "rank",
    }
    assert set(as_json["sessions"][0]["specs"]["reach_goal"]) == {"rho", "z", "satisfied"}


def test_a_batch_loads_each_task_file_once(recorded, tmp_path, monkeypatch):
    """Loading a task validates its env config (a grid builds its env): once per batch, not
    once per session; with --task, by name or by path, too."""
    _, good, bad = recorded
    many = tmp_path / "many"
    many.mkdir()
    for copy in range(8):
        for session in good + bad:
            for path in (session.path, session.path.with_suffix(".pegc")):
                (many / f"{copy}-{path.name}").write_bytes(path.read_bytes())
    loads = []

    def counting_load_task(name_or_path):
        loads.append(str(name_or_path))
        return load_task(name_or_path)

    monkeypatch.setattr(scoring, "load_task", counting_load_task)
    monkeypatch.setattr(scoring, "MAX_CHUNK", 4)  # several chunks share the task
    assert len(score_paths([many]).sessions) == 8 * len(good + bad)
    assert loads == [(TASKS_DIR / "grid-5x5.toml").as_posix()]
    loads.clear()
    task_file = load_task("grid-5x5").path
    assert len(score_paths([many], task=str(task_file)).sessions) == 40
    assert loads == [str(task_file)]


def test_a_graph_for_another_task_is_refused(recorded):
    folder, _, _ = recorded
    car_graph = nx.DiGraph([("avoid_obstacles", "reach_goal"), ("stay_in_workspace", "reach_goal")])
    with pytest.raises(ConfigError, match="the graph does not fit task grid-5x5"):
        score_paths([folder], graph=car_graph)


def test_a_process_pool_gives_the_same_result(recorded):
    folder, _, _ = recorded
    assert score_paths([folder], workers=2).as_json() == score_paths([folder]).as_json()


def test_a_session_the_task_cannot_score_is_an_error_naming_both_worlds(recorded):
    folder, good, bad = recorded
    result = score_paths([folder], task="car-2d")
    assert not result.sessions and len(result.errors) == len(good) + len(bad)
    assert all(
        "recorded in peg_studio/GridWorld-v0 (task grid-5x5)" in e.error
        and "drop --task" in e.error
        for e in result.errors
    )


def test_discarded_sessions_are_skipped_unless_asked_for(tmp_path):
    kept = record_grid_session(tmp_path, seed=0)
    thrown = record_grid_session(tmp_path, seed=1, outcome="discarded")
    result = score_paths([tmp_path])
    assert [s.path for s in result.sessions] == [str(kept.path)]
    assert [(s.path, s.reason) for s in result.skipped] == [(str(thrown.path), "discarded")]
    assert len(score_paths([tmp_path], include_discarded=True).sessions) == 2


def test_incomplete_sessions_are_skipped_unless_asked_for(tmp_path):
    # a take stopped after one step scores well on what it never attempted
    finished = record_grid_session(tmp_path, seed=0, outcome=None)
    parked = record_grid_session(tmp_path, seed=0, outcome=None, stop_after=1)
    assert parked.outcome == "stopped" and parked.incomplete and not finished.incomplete
    result = score_paths([tmp_path])
    assert [s.path for s in result.sessions] == [str(finished.path)]
    assert [s.reason for s in result.skipped] == ["incomplete: stopped before the episode ended"]
    both = score_paths([tmp_path], include_incomplete=True)
    assert {s.path for s in both.sessions} == {str(finished.path), str(parked.path)}


def test_progress_is_reported_and_can_cancel(recorded):
    folder, _, _ = recorded
    seen = []
    score_paths([folder], progress=lambda done, total, message: seen.append((done, total)))
    assert seen[0] == (0, 5) and seen[-1] == (5, 5)
    with pytest.raises(Cancelled):
        score_paths([folder], progress=lambda done, total, message: done == 0)
    with pytest.raises(ConfigError, match="workers"):
        score_paths([folder], workers=0)


def test_long_sessions_are_read_a_few_at_a_time(recorded, monkeypatch):
    folder, _, _ = recorded
    seen = []
    score_paths([folder], progress=lambda done, total, message: seen.append(done))
    assert seen == [0, 2, 4, 5]  # four chunks a worker, at most
    monkeypatch.setattr(scoring, "MAX_CHUNK_BYTES", 1)  # every file is longer
    seen.clear()
    score_paths([folder], progress=lambda done, total, message: seen.append(done))
    assert seen == [0, 1, 2, 3, 4, 5]


RTAMT_TEXT = {
    "avoid_obstacles": {"grid": "always(d_obs >= 1)", "car": "always(d_obs >= 3)"},
    "stay_in_workspace": {"car": "always((x >= 0) and (x <= 30) and (y >= 0) and (y <= 25))"},
    "reach_goal": {"grid": "eventually(d_goal < 1)", "car": "eventually(d_goal < 1)"},
    "reach_goal_fast": {"grid": "eventually[0:{T_goal}](d_goal < 1)"},
}


@pytest.mark.parametrize("task_name", ["grid-8x8", "car-2d"])
def test_the_bundled_examples_score_as_rtamt_does(task_name):
    """The whole path, file to rho, against the reference STL implementation."""
    rtamt = pytest.importorskip("rtamt")
    from peg_studio.paths import EXAMPLES_DIR

    task = load_task(task_name)
    result = score_paths([EXAMPLES_DIR], task=task_name)
    lines = [line for line in result.sessions if Path(line.path).name.startswith(task_name + "-")]
    assert len(lines) >= 2
    for line in lines:
        session = read_session(line.path)
        for spec in task.specs:
            text = RTAMT_TEXT[spec.name][world_of(task).name].format(
                T_goal=int(session.params.get("T_goal", 0))
            )
            monitor = rtamt.StlDiscreteTimeSpecification()
            for name in ("d_obs", "d_goal", "x", "y"):
                monitor.declare_var(name, "float")
            monitor.spec = text
            monitor.parse()
            data = {"time": list(range(len(session.sim_time)))}
            data.update({n: session.signals[n].tolist() for n in ("d_obs", "d_goal", "x", "y")})
            expected = monitor.evaluate(data)[0][1]
            assert line.specs[spec.name][0] == pytest.approx(expected, abs=1e-9), (
                line.path,
                spec.name,
            )
