"""One training pipeline: `peg-studio train` and the studio's training job see the same
checks, the same errors and write the same policy files."""

import json
import re
from pathlib import Path

import pytest
from session_helpers import record_grid_session

from peg_studio.cli import main
from peg_studio.errors import ConfigError
from peg_studio.experiments.grid import grid_task, record_grid_demonstrations
from peg_studio.learn.rl.double_q import QPolicy
from peg_studio.ui.training import train_job
from peg_studio.worlds.training import TrainRequest

POLICY_FILES = ("policy.npz", "policy.json", "graph.json")


@pytest.fixture(scope="module")
def one_map(tmp_path_factory):
    """Two grid-5x5 sessions on the task's own map."""
    folder = tmp_path_factory.mktemp("one-map")
    task = grid_task(5)
    sessions = record_grid_demonstrations(task, task.make_env(), 2, seed=0, out_dir=folder)
    return [str(session.path) for session in sessions]


@pytest.fixture(scope="module")
def two_maps(one_map, tmp_path_factory):
    """The two sessions above and one more recorded on another map of the same task."""
    folder = tmp_path_factory.mktemp("other-map")
    task = grid_task(5)
    other = record_grid_demonstrations(task, task.make_env(map_seed=9), 1, seed=5, out_dir=folder)
    return [*one_map, str(other[0].path)]


def test_the_cli_and_the_studio_write_byte_identical_grid_policies(one_map, tmp_path, capsys):
    cli, studio = tmp_path / "cli", tmp_path / "studio"
    assert main(["train", *one_map, "--task", "grid-5x5", "--out", str(cli)]) == 0
    result = train_job("grid-5x5", one_map, TrainRequest(), str(studio))
    assert result["policy"] == str(studio / "policy.npz")
    for name in POLICY_FILES:
        assert (cli / name).read_bytes() == (studio / name).read_bytes(), name
    out = capsys.readouterr().out
    success = re.search(r"success (\d+)%", out).group(1)
    assert f"{result['evaluation']['success_rate']:.0%}" == f"{success}%"
    # The default budget the help states (50 episodes per state) is the one used.
    assert len(QPolicy.load(cli / "policy.npz").episode_returns) == 50 * 25


def test_sessions_on_two_maps_are_refused_the_same_way_by_both(two_maps, tmp_path, capsys):
    assert main(["train", *two_maps, "--task", "grid-5x5", "--out", str(tmp_path / "a")]) == 1
    cli_error = capsys.readouterr().err.strip()
    with pytest.raises(ConfigError) as studio_error:
        train_job("grid-5x5", two_maps, TrainRequest(), str(tmp_path / "b"))
    assert cli_error.endswith(f"error: {studio_error.value}")
    assert len(cli_error.splitlines()) == 1
    message = str(studio_error.value)
    assert "3 sessions were recorded on 2 different maps" in message
    assert re.search(r"map 5x5-[0-9a-f]{6} \(2: .*\); map 5x5-[0-9a-f]{6} \(1: ", message)
    assert "train on the sessions of one map" in message
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_options_of_another_world_are_refused(one_map, tmp_path, capsys):
    out = str(tmp_path / "x")
    assert main(["train", *one_map, "--out", out, "--timesteps", "10"]) == 1
    assert "--timesteps does not apply to grid tasks" in capsys.readouterr().err
    assert main(["train", *one_map, "--out", out, "--expert"]) == 1
    assert "no 'expert' reward" in capsys.readouterr().err


def test_the_cli_and_the_studio_train_the_same_car_policy(tmp_path, capsys):
    """PPO on a tiny budget: the saved network weights are byte-identical (the JSON records
    wall-clock times, so it differs)."""
    from peg_studio.experiments.demonstrations import record_synthetic
    from peg_studio.tasks import load_task
    from peg_studio.worlds import world_of

    task = load_task("car-2d")
    recorded = record_synthetic(task, task.make_env(), ["good", "bad"], seed=0, out_dir=tmp_path)
    paths = [str(session.path) for session in recorded]
    cli, studio = tmp_path / "cli", tmp_path / "studio"
    assert main(["train", *paths, "--out", str(cli), "--timesteps", "128"]) == 0
    result = train_job("car-2d", paths, TrainRequest(budget=128), str(studio))
    assert (cli / "ppo_learned.pt").read_bytes() == Path(result["policy"]).read_bytes()
    recipe = world_of(task).recipe
    again = [recipe.rollouts(task, p / "ppo_learned.pt", episodes=2, seed=0) for p in (cli, studio)]
    assert again[0] == again[1]


def test_the_cli_and_the_studio_take_the_same_choices_and_keep_them(one_map, tmp_path, capsys):
    cli, studio = tmp_path / "cli", tmp_path / "studio"
    choices = ["--seed", "3", "--graph-aggregate", "votes", "--hard-above-soft"]
    assert main(["train", *one_map, "--out", str(cli), "--episodes", "40", *choices]) == 0
    request = TrainRequest(seed=3, budget=40, graph_aggregate="votes", hard_above_soft=True)
    train_job("grid-5x5", one_map, request, str(studio))
    for name in POLICY_FILES:
        assert (cli / name).read_bytes() == (studio / name).read_bytes(), name
    records = [json.loads((folder / "run.json").read_text()) for folder in (cli, studio)]
    assert records[0] == records[1]
    configuration = records[0]["configuration"]
    assert configuration["seed"] == 3 and configuration["graph_aggregate"] == "votes"
    assert configuration["hard_above_soft"] and len(configuration["sessions"]) == 2
    assert records[0]["result"]["policy"] == "policy.npz"
    # hard above soft: every hard specification is above every soft one in the graph
    edges = [tuple(edge) for edge in records[0]["result"]["graph_edges"]]
    task = grid_task(5)
    hard = {spec.name for spec in task.specs if spec.hard}
    soft = {spec.name for spec in task.specs} - hard
    assert hard and soft and {(h, s) for h in hard for s in soft} <= set(edges)
    assert not any(u in soft and v in hard for u, v in edges)


def test_incomplete_sessions_train_only_when_included(tmp_path, capsys):
    parked = record_grid_session(tmp_path / "takes", seed=0, outcome=None, stop_after=1)
    assert parked.incomplete
    out = str(tmp_path / "run")
    assert main(["train", str(parked.path), "--out", out, "--episodes", "5"]) == 1
    (error,) = capsys.readouterr().err.splitlines()
    assert "no usable demonstration" in error and "--include-incomplete" in error
    included = ["--episodes", "5", "--include-incomplete"]
    assert main(["train", str(parked.path), "--out", out, *included]) == 0


def test_replay_warns_once_when_a_car_policy_was_trained_on_the_task_before_it_changed(
    tmp_path, capsys
):
    """A car policy trained on car-2d as it was before the steering fix (no rolling
    resistance): replayed on today's car-2d, one line says the task changed and to retrain."""
    from peg_studio.learn.rl.ppo import train_car_policy
    from peg_studio.paths import TASKS_DIR
    from peg_studio.tasks import load_task

    today = (TASKS_DIR / "car-2d.toml").read_text(encoding="utf-8")
    before = tmp_path / "car-2d.toml"
    before.write_text(today.replace("rolling_resistance_m_s2 = 1.5\n", ""), encoding="utf-8")
    old_task = load_task(before)
    assert old_task.name == "car-2d" and old_task.file_hash != load_task("car-2d").file_hash
    policy = train_car_policy(
        old_task, "expert", seed=0, total_timesteps=128, out_dir=tmp_path / "policy"
    )
    replay = ["replay", str(policy), "--episodes", "1", "--task"]
    assert main([*replay, "car-2d"]) == 0
    warnings = [line for line in capsys.readouterr().err.splitlines() if "warning" in line]
    assert warnings == [
        "peg-studio replay: warning: task car-2d changed since this policy was trained on it; "
        "retrain it (it still follows the old task)"
    ]
    assert main([*replay, str(before)]) == 0
    assert "warning" not in capsys.readouterr().err
