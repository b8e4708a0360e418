"""`peg-studio train`, `replay` and `experiment` through the CLI, on small grids."""

import json
import re
import shutil
import subprocess
import sys

import pytest

from peg_studio.cli import main
from peg_studio.experiments.grid import DEMONSTRATOR, grid_task, record_grid_demonstrations
from peg_studio.tasks import load_task
from peg_studio.worlds.training import retrain_warning


@pytest.fixture(scope="module")
def sessions_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sessions")
    task = grid_task(5)
    record_grid_demonstrations(task, task.make_env(), 3, seed=0, out_dir=folder)
    return folder


@pytest.fixture(scope="module")
def trained(sessions_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("model")
    code = main(
        ["train", str(sessions_dir), "--task", "grid-5x5", "--out", str(out), "--episodes", "300"]
    )
    assert code == 0
    return out


def test_train_writes_tables_description_and_graph(trained):
    about = json.loads((trained / "policy.json").read_text())
    assert about["kind"] == "double_q"
    assert about["metadata"]["task"] == "grid-5x5"
    assert about["metadata"]["graph"] == "learned"
    assert len(about["metadata"]["sessions"]) == 3
    assert about["config"]["episodes"] == 300
    assert (trained / "policy.npz").is_file() and (trained / "graph.json").is_file()


def test_train_warns_when_no_demonstration_is_worth_following(tmp_path, capsys):
    task = grid_task(5)
    record_grid_demonstrations(
        task, task.make_env(), 2, seed=0, out_dir=tmp_path, demonstrator="bad"
    )
    out = tmp_path / "model"
    argv = ["train", str(tmp_path), "--task", "grid-5x5", "--out", str(out), "--episodes", "50"]
    assert main(argv) == 0
    assert "warning: no demonstration reaches the goal" in capsys.readouterr().err
    assert (out / "policy.npz").is_file()


def test_train_with_a_given_graph_or_the_manual_dag(sessions_dir, trained, tmp_path, capsys):
    graph = trained / "graph.json"
    args = ["train", str(sessions_dir), "--out", str(tmp_path / "g"), "--episodes", "100"]
    assert main([*args, "--graph", str(graph)]) == 0
    assert main([*args[:3], str(tmp_path / "m"), *args[4:], "--manual"]) == 0
    manual = json.loads((tmp_path / "m" / "policy.json").read_text())["metadata"]
    assert manual["graph"] == "manual"
    assert manual["graph_edges"] == [list(e) for e in grid_task(5).manual_dag]
    assert main([*args, "--manual", "--graph", str(graph)]) == 2


def test_replay_reports_and_draws_a_gif(trained, tmp_path, capsys):
    gif = tmp_path / "replay.gif"
    code = main(
        [
            "replay",
            str(trained / "policy.npz"),
            "--task",
            "grid-5x5",
            "--episodes",
            "4",
            "--gif",
            str(gif),
            "--gif-episodes",
            "2",
        ]
    )
    out = capsys.readouterr().out
    assert code == 0
    assert "4 episodes: success" in out and "episode 3 (seed 3)" in out
    from PIL import Image

    reported = int(re.search(r"wrote .*replay\.gif \((\d+) frames\)", out).group(1))
    with Image.open(gif) as written:
        assert written.n_frames == reported


def test_train_help_states_the_defaults_the_code_uses(capsys, monkeypatch, tmp_path):
    assert main(["train", "--help"]) == 0
    help_text = " ".join(capsys.readouterr().out.split())
    stated = re.search(r"--timesteps TIMESTEPS car: PPO timesteps \(default ([\d,]+)\)", help_text)
    assert stated is not None, help_text
    assert "--episodes EPISODES grid: Double-Q episodes (default 50 per state)" in help_text
    used = {}

    def fake_train(task, reward, **options):
        used.update(options)
        raise PegError("stopped before PPO")

    from peg_studio.errors import PegError
    from peg_studio.experiments.demonstrations import record_synthetic
    from peg_studio.learn.rl import ppo

    car = load_task("car-2d")
    record_synthetic(car, car.make_env(), ["good"], seed=0, out_dir=tmp_path)
    monkeypatch.setattr(ppo, "train_car_policy", fake_train)
    assert main(["train", str(tmp_path), "--expert", "--out", str(tmp_path / "out")]) == 1
    assert "stopped before PPO" in capsys.readouterr().err
    assert used["total_timesteps"] == int(stated.group(1).replace(",", ""))


def test_replay_warns_when_the_task_file_changed_since_training(trained, tmp_path, capsys):
    for name in ("policy.npz", "policy.json"):
        shutil.copy(trained / name, tmp_path / name)
    described = json.loads((tmp_path / "policy.json").read_text())
    assert described["metadata"]["task_file_hash"] == load_task("grid-5x5").file_hash
    described["metadata"]["task_file_hash"] = "0" * 64  # trained on an earlier grid-5x5.toml
    (tmp_path / "policy.json").write_text(json.dumps(described))
    for policy, warned in ((trained, False), (tmp_path, True)):
        assert main(["replay", str(policy / "policy.npz"), "--task", "grid-5x5"]) == 0
        err = capsys.readouterr().err
        assert ("warning: task grid-5x5 changed since this policy" in err) == warned
        assert ("retrain it" in err) == warned and len(err.splitlines()) == warned
    assert retrain_warning(load_task("grid-5x5"), tmp_path / "none.npz") is None  # replay says why


def test_replay_refuses_a_policy_of_another_task(trained, capsys):
    code = main(["replay", str(trained / "policy.npz"), "--task", "grid-8x8"])
    assert code == 1
    assert "trained for task 'grid-5x5'" in capsys.readouterr().err


def test_experiment_grid_prints_the_table_and_writes_the_json(tmp_path, capsys):
    path = tmp_path / "grid.json"
    code = main(
        [
            "experiment",
            "grid",
            "--size",
            "5",
            "--slip",
            "0.1",
            "--demos",
            "2",
            "--trials",
            "5",
            "--episodes",
            "200",
            "--json",
            str(path),
        ]
    )
    assert code == 0
    out = capsys.readouterr().out
    assert "peglearn" in out and f"demonstrations by {DEMONSTRATOR} " in out
    summary = json.loads(path.read_text())
    assert set(summary) == {"peglearn", "manual", "maxent_irl", "mce_irl", "optimal"}
    for row in summary.values():
        assert set(row) == {"success_rate", "violation_rate", "mean_steps", "seconds"}


def test_experiment_grid_takes_the_clicker_by_name(capsys):
    argv = ["experiment", "grid", "--size", "5", "--demos", "1", "--trials", "2"]
    assert main([*argv, "--episodes", "50", "--demonstrator", "good"]) == 0
    assert "demonstrations by good " in capsys.readouterr().out
    assert main([*argv, "--demonstrator", "great"]) == 2
    assert "unknown grid clicker 'great'; choose good, careful" in capsys.readouterr().err


def test_experiment_car_checks_its_arguments(capsys):
    assert main(["experiment", "car", "--demos", "2", "--bad", "3"]) == 2
    assert "--bad 3 exceeds --demos 2" in capsys.readouterr().err
    assert main(["experiment", "fly"]) == 2


def test_replay_runs_as_a_program(trained):
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "peg_studio",
            "replay",
            str(trained / "policy.npz"),
            "--task",
            "grid-5x5",
            "--episodes",
            "2",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert "2 episodes: success" in done.stdout


def test_replay_evaluates_on_the_tasks_own_map_and_refuses_another(trained, tmp_path, capsys):
    """A policy.json naming a 1x2 map (start beside the goal) would score 100 %: refused."""
    for name in ("policy.npz", "policy.json"):
        shutil.copy(trained / name, tmp_path / name)
    described = json.loads((tmp_path / "policy.json").read_text())
    described["metadata"]["env_config"]["desc"] = ["SG"]
    (tmp_path / "policy.json").write_text(json.dumps(described))
    assert main(["replay", str(tmp_path / "policy.npz"), "--task", "grid-5x5"]) == 1
    assert "trained on another map than task 'grid-5x5'" in capsys.readouterr().err
