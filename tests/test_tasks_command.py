"""`peg-studio tasks` prints every task with its specs, as text or JSON."""

import json
import subprocess
import sys

from peg_studio.cli import main


def test_lists_all_tasks_with_specs(capsys):
    assert main(["tasks"]) == 0
    out = capsys.readouterr().out
    assert "grid-8x8  (grid, peg_studio/GridWorld-v0)" in out
    assert "avoid_obstacles  hard  scale 1  G(d_obs >= 1)" in out
    assert "manual DAG: avoid_obstacles -> reach_goal" in out


def test_json_for_one_task(capsys):
    assert main(["tasks", "grid-5x5", "--json"]) == 0
    (task,) = json.loads(capsys.readouterr().out)
    assert task["name"] == "grid-5x5" and task["env_config"]["nrow"] == 5
    assert [spec["hard"] for spec in task["specs"]] == [True, False, False]


def test_unknown_task_is_one_line_and_exit_1(capsys):
    assert main(["tasks", "nope"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("peg-studio: error: unknown task 'nope'") and err.count("\n") == 1


def test_runs_as_a_program():
    result = subprocess.run(
        [sys.executable, "-m", "peg_studio", "tasks"], capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 0 and "reach_goal_fast" in result.stdout
