"""The car experiment end to end with tiny settings: every phase, from recording to tests."""

import json

import pytest

from peg_studio.errors import ConfigError
from peg_studio.experiments.car import run_car_experiment, summarize
from peg_studio.learn.car_reward import RewardFitConfig
from peg_studio.learn.rl.ppo import CarTrainingConfig, PPOConfig, rollout_policy
from peg_studio.session import iter_session_paths
from peg_studio.tasks import load_task

TINY_TRAINING = CarTrainingConfig(
    ppo=PPOConfig(n_envs=2, n_steps=64, batch_size=64, n_epochs=1, net_arch=(8,)),
    max_episode_steps=40,
)


def test_car_experiment_runs_every_phase(tmp_path):
    calls = []
    result = run_car_experiment(
        demos=3,
        bad=1,
        seed=0,
        timesteps=128,
        test_episodes=2,
        out_dir=tmp_path,
        reward_config=RewardFitConfig(hidden=(16,), epochs=2),
        training=TINY_TRAINING,
        progress=lambda *a: calls.append(a),
    )
    json.dumps(result)
    assert result["demonstrations"]["outcomes"] == [
        "goal_reached",
        "goal_reached",
        "hard_violation",
    ]
    assert len(result["scores"]) == 3 and result["scores"][2] < min(result["scores"][:2])
    assert sum(result["weights"].values()) == pytest.approx(1.0)
    assert result["reward_inference_seconds"] > 0
    task = load_task(result["settings"]["task"])
    first_test_seed = result["settings"]["test_seeds"][0]
    for key in ("peglearn", "expert"):
        assert result[key]["episodes"] == 2
        # the reported test numbers are those of the saved policy on the stated test seeds
        again = rollout_policy(result[key]["policy"], task, episodes=2, seed=first_test_seed)
        assert {name: result[key][name] for name in again.summary()} == again.summary()
        assert result[key]["train_seconds"] > 0
    assert (tmp_path / "policy-learned" / "ppo_learned.json").is_file()
    assert (tmp_path / "graph.json").is_file()
    assert len(list(iter_session_paths([tmp_path / "sessions"]))) == 3
    done = [c[0] for c in calls]
    assert done == sorted(done) and done[-1] == calls[-1][1]
    assert "PPO, PeGLearn reward" in summarize(result)


def test_car_experiment_rejects_impossible_counts():
    with pytest.raises(ConfigError, match="bad <= demos"):
        run_car_experiment(demos=2, bad=3)
