"""The grid experiment end to end on a small map, the training pipeline, and the GIF canvas."""

import json

import numpy as np
import pytest

from peg_studio.errors import ConfigError
from peg_studio.experiments.grid import (
    METHODS,
    grid_task,
    record_grid_demonstrations,
    run_grid_experiment,
    run_grid_sweep,
    write_sweep_report,
)
from peg_studio.learn.gif import GifWriter, replay_calls
from peg_studio.learn.graph import load_graph
from peg_studio.learn.rl.double_q import DoubleQConfig, QPolicy
from peg_studio.sim.canvas import RecordingCanvas
from peg_studio.sim.render import ImageCanvas
from peg_studio.worlds.grid.env import GridWorldEnv
from peg_studio.worlds.grid.recipe import (
    grid_env_for_sessions,
    grid_rewards,
    save_grid_policy,
    train_grid_policy,
)

SMALL = {"size": 5, "slip": 0.1, "demos": 3, "trials": 10, "config": DoubleQConfig(episodes=600)}


@pytest.fixture(scope="module")
def small_run():
    return run_grid_experiment(seed=1, **SMALL)


def test_every_method_is_measured_on_the_same_map(small_run):
    summary = small_run.to_json()
    assert list(summary) == list(METHODS)
    for method, row in summary.items():
        assert set(row) == {"success_rate", "violation_rate", "mean_steps", "seconds"}, method
        evaluation = small_run.methods[method].evaluation
        assert len(evaluation.successes) == SMALL["trials"]
        assert row["success_rate"] == pytest.approx(np.mean(evaluation.successes))
        assert row["violation_rate"] == pytest.approx(np.mean(evaluation.violations))
        assert row["mean_steps"] == pytest.approx(np.mean(evaluation.steps))
        assert not any(np.logical_and(evaluation.successes, evaluation.violations)), method
        assert row["seconds"] > 0
    json.dumps(summary)  # plain Python numbers
    assert len(small_run.demo_outcomes) == 3
    assert len(small_run.desc) == 5
    # The optimum's evaluation agrees with its planned probability within sampling noise.
    assert abs(summary["optimal"]["success_rate"] - small_run.optimal_probability) < 0.35
    exact = {name: result.exact_success for name, result in small_run.methods.items()}
    # the planned optimum's Markov chain gives back the planner's own success probability
    assert exact["optimal"] == pytest.approx(small_run.optimal_probability, abs=1e-9)
    assert max(exact.values()) <= exact["optimal"] + 1e-9  # nothing beats the optimum
    # on this small, nearly deterministic map PeGLearn learns the optimum's route
    assert exact["peglearn"] >= 0.99 * exact["optimal"]


HEADLINE_MAPS = range(8)
"""Seeds of the 8x8 maps of docs/results/grid.md's setting on which the headline is checked."""


def test_peglearn_reaches_nine_tenths_of_the_optimum_exactly():
    # The headline grid result (docs/results/grid.md) with its own settings (8x8, slip 0.2,
    # 5 careful demonstrations, the default Double-Q budget), on a fixed set of maps. The
    # exact success probabilities need no trials: one per method only keeps the run short.
    runs = [
        run_grid_experiment(seed=seed, methods=("peglearn", "optimal"), trials=1)
        for seed in HEADLINE_MAPS
    ]
    learned = np.array([run.methods["peglearn"].exact_success for run in runs])
    optimum = np.array([run.methods["optimal"].exact_success for run in runs])
    assert learned.mean() >= 0.9 * optimum.mean(), (learned, optimum)
    assert np.all(learned >= 0.85 * optimum), (learned, optimum)  # no map falls far behind


def test_the_table_names_every_method_and_phase(small_run):
    table = small_run.table()
    for word in (*METHODS, "graph", "training", "evaluation", "planning", "record"):
        assert word in table


def test_the_irl_baselines_report_their_steps_to_converge(small_run):
    steps = {name: result.fit_steps for name, result in small_run.methods.items()}
    assert steps["maxent_irl"] > 0 and steps["mce_irl"] > 0
    assert {name for name, value in steps.items() if value is None} == {
        "peglearn",
        "manual",
        "optimal",
    }
    assert f"mce_irl converged in {steps['mce_irl']} L-BFGS steps" in small_run.table()


def test_the_clicker_is_chosen_and_recorded(small_run, tmp_path):
    assert small_run.demonstrator == "careful"
    result = run_grid_experiment(
        seed=1, methods=("optimal",), demonstrator="good", sessions_dir=tmp_path, **SMALL
    )
    assert result.demonstrator == "good" and "demonstrations by good" in result.table()
    headers = [json.loads(p.read_text().splitlines()[0]) for p in tmp_path.glob("*.pegs")]
    assert len(headers) == 3 and {h["operator"] for h in headers} == {"synthetic:good"}


def test_same_seed_same_result():
    methods = ("peglearn", "optimal")
    first = run_grid_experiment(seed=2, methods=methods, **SMALL)
    second = run_grid_experiment(seed=2, methods=methods, **SMALL)
    strip = {m: {k: v for k, v in r.items() if k != "seconds"} for m, r in first.to_json().items()}
    again = {m: {k: v for k, v in r.items() if k != "seconds"} for m, r in second.to_json().items()}
    assert strip == again
    assert first.desc == second.desc and first.demo_scores == second.demo_scores


def test_bad_arguments_are_clear_errors():
    with pytest.raises(ConfigError, match="unknown methods"):
        run_grid_experiment(methods=("peglearn", "bc"), **SMALL)
    with pytest.raises(ConfigError, match="at least one demonstration"):
        run_grid_experiment(**{**SMALL, "demos": 0})


def test_training_from_recorded_sessions_uses_their_map(tmp_path):
    task = grid_task(5)
    env = task.make_env(map_seed=4)
    sessions = record_grid_demonstrations(task, env, 2, seed=0, out_dir=tmp_path)
    rebuilt = grid_env_for_sessions(task, sessions)
    assert rebuilt.unwrapped.desc == env.unwrapped.desc
    training = train_grid_policy(
        task, sessions, env=rebuilt, graph="manual", config=DoubleQConfig(episodes=100)
    )
    assert set(training.phases) >= {"graph", "rewards", "training"}
    assert training.rewards.shape == (25,)
    assert training.rewards.max() > 0 and training.warning is None
    assert list(training.graph.edges) == [tuple(e) for e in task.manual_dag]
    other = record_grid_demonstrations(
        task, task.make_env(map_seed=9), 1, seed=0, out_dir=tmp_path / "other"
    )
    with pytest.raises(ConfigError, match="different maps"):
        grid_env_for_sessions(task, [*sessions, *other])


def test_a_saved_grid_policy_records_what_it_was_trained_on(tmp_path):
    task = grid_task(5)
    env = task.make_env(map_seed=4)
    sessions = record_grid_demonstrations(task, env, 2, seed=0, out_dir=tmp_path / "demos")
    training = train_grid_policy(
        task, sessions, env=env, graph="learned", config=DoubleQConfig(episodes=50)
    )
    preview = grid_rewards(task, sessions, env.unwrapped, graph="learned")
    assert np.array_equal(preview.rewards, training.rewards)
    assert np.array_equal(preview.scores, training.scores)
    path = save_grid_policy(
        training,
        tmp_path / "out",
        task=task,
        env=env,
        sessions=sessions,
        graph="learned",
        seed=0,
        note="extra",
    )
    loaded = QPolicy.load(path)
    assert np.array_equal(loaded.actions, training.policy.actions)
    about = loaded.metadata
    assert about["task"] == task.name and about["graph"] == "learned" and about["note"] == "extra"
    assert about["env_config"]["desc"] == list(env.unwrapped.desc)
    assert about["sessions"] == [str(s.path) for s in sessions]
    assert about["scores"] == [float(x) for x in training.scores]
    assert set(load_graph(tmp_path / "out" / "graph.json").edges) == set(training.graph.edges)


def test_sweep_report_writes_table_plot_and_json(tmp_path):
    results = [
        run_grid_experiment(
            seed=seed,
            slip=slip,
            methods=("peglearn", "optimal"),
            **{k: v for k, v in SMALL.items() if k != "slip"},
        )
        for slip in (0.1, 0.3)
        for seed in (0, 1)
    ]
    paths = write_sweep_report(results, tmp_path)
    names = sorted(p.name for p in paths)
    assert names == ["grid-sweep.json", "grid-sweep.md", "grid-sweep.png"]
    text = (tmp_path / "grid-sweep.md").read_text()
    assert "| 5 | 0.1 | 3 |" in text and "peglearn" in text
    assert "demonstrations by the careful clicker" in text
    rows = json.loads((tmp_path / "grid-sweep.json").read_text())
    assert [row["methods"] for row in rows] == [result.to_json() for result in results]
    assert {row["demonstrator"] for row in rows} == {"careful"}
    assert set(rows[0]["exact_success"]) == {"peglearn", "optimal"}
    assert "Exact success probability" in text
    write_sweep_report(rows, tmp_path / "redrawn")  # from the JSON alone
    assert (tmp_path / "redrawn" / "grid-sweep.md").read_text() == text


def test_recorded_frames_replay_identically_and_save_as_gif(tmp_path):
    env = GridWorldEnv(desc=("SFG",), slip=0.0)
    env.reset(seed=0)
    recording = RecordingCanvas()
    env.draw(recording)
    direct = ImageCanvas(env.world_bounds)
    env.draw(direct)
    replayed = ImageCanvas(env.world_bounds)
    replay_calls(recording, replayed)
    assert np.array_equal(np.asarray(direct.image), np.asarray(replayed.image))

    gif = GifWriter(fps=5)
    gif.capture(env)
    env.step(2)
    gif.capture(env)
    gif.capture(env)  # a step that changed nothing (a move into a wall): the same picture
    saved = gif.save(tmp_path / "run.gif")
    from PIL import Image

    with Image.open(saved.path) as loaded:
        assert loaded.n_frames == saved.frames == 2
        loaded.seek(1)
        assert loaded.info["duration"] == 400  # shown for both steps
    with pytest.raises(Exception, match="no frames"):
        GifWriter().save(tmp_path / "empty.gif")


def test_the_sweep_does_not_depend_on_the_number_of_workers():
    settings = {"sizes": (5,), "slips": (0.2,), "seeds": (0, 1), "demos": 2, "trials": 5}
    settings["methods"] = ("optimal",)
    alone = run_grid_sweep(**settings)
    pooled = run_grid_sweep(**settings, workers=2)
    assert [r.seed for r in alone] == [0, 1]
    assert [r.methods["optimal"].evaluation for r in alone] == [
        r.methods["optimal"].evaluation for r in pooled
    ]
