"""The robot experiment end to end at a small budget: every phase, the four trainings, the
CLI's table."""

import json

import pytest

from peg_studio.cli import main
from peg_studio.errors import ConfigError
from peg_studio.experiments.robot import run_robot_experiment, summarize
from peg_studio.tasks import load_task
from peg_studio.worlds.robot.learning import rollout_robot_policy

SMALL = {"good": 2, "noisy": 1, "bad": 1, "bad-wander": 1}


def test_robot_experiment_runs_every_phase(tmp_path):
    calls = []
    result = run_robot_experiment(
        seed=0,
        demonstrations=SMALL,
        timesteps={"ppo": 256, "tqc": 128},
        test_episodes=2,
        out_dir=tmp_path,
        progress=lambda *a: calls.append(a),
    )
    json.dumps(result)
    outcomes = result["demonstrations"]["outcomes"]
    assert outcomes[:3] == ["goal_reached"] * 3 and outcomes[3:] == ["hard_violation"] * 2
    scores = result["scores"]
    assert max(scores[3:]) < min(scores[:3])
    assert sum(result["weights"].values()) == pytest.approx(1.0)
    assert result["reward_inference_seconds"] > 0
    task = load_task(result["settings"]["task"])
    first_test_seed = result["settings"]["test_seeds"][0]
    assert set(result["runs"]) == {"ppo-learned", "ppo-expert", "tqc-learned", "tqc-expert"}
    for run in result["runs"].values():
        assert run["episodes"] == 2 and run["train_seconds"] > 0 and run["train_cpu_seconds"] > 0
        # the reported test numbers are those of the saved policy on the stated test seeds
        again = rollout_robot_policy(run["policy"], task, episodes=2, seed=first_test_seed)
        assert {name: run[name] for name in again.summary()} == again.summary()
    assert (tmp_path / "policy-tqc-learned" / "tqc_learned.json").is_file()
    done = [c[0] for c in calls]
    assert done == sorted(done) and done[-1] == calls[-1][1]
    table = summarize(result)
    assert "| TQC | PeGLearn |" in table and "Reward inference from 5 demonstrations" in table


def test_robot_experiment_rejects_an_empty_budget():
    with pytest.raises(ConfigError, match="at least 1"):
        run_robot_experiment(timesteps={"ppo": 0, "tqc": 1})


def test_the_cli_runs_it_and_writes_the_json(tmp_path, capsys, monkeypatch):
    import peg_studio.experiments.robot as robot

    monkeypatch.setattr(robot, "DEMONSTRATIONS", {"good": 1, "bad": 1})
    out = tmp_path / "robot.json"
    command = ["experiment", "robot", "--ppo-timesteps", "128", "--tqc-timesteps", "64"]
    assert main([*command, "--episodes", "1", "--json", str(out)]) == 0
    assert "| PPO | expert |" in capsys.readouterr().out
    assert json.loads(out.read_text())["settings"]["timesteps"] == {"ppo": 128, "tqc": 64}
