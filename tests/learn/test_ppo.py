"""PPO plumbing: progress callback, cancellation, policy metadata, car training and rollouts."""

import contextlib
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest

from peg_studio.errors import Cancelled, ConfigError, PegError
from peg_studio.learn.rl.ppo import (
    PPOConfig,
    read_metadata,
    train_ppo,
    write_metadata,
)

TINY = PPOConfig(n_envs=2, n_steps=64, batch_size=64, n_epochs=1, net_arch=(8,))


def pendulum(_seed):
    return gym.make("Pendulum-v1")


def test_progress_callback_reports_and_reaches_the_total():
    calls = []
    model = train_ppo(
        pendulum, seed=0, total_timesteps=256, config=TINY, progress=lambda *a: calls.append(a)
    )
    assert model.num_timesteps >= 256
    done = [c[0] for c in calls]
    assert done == sorted(done) and done[-1] == 256 and all(c[1] == 256 for c in calls)


def test_progress_returning_false_cancels_training():
    seen = []

    def stop_early(done, total, message):
        seen.append(done)
        return done < 100

    with pytest.raises(Cancelled, match="cancelled at"):
        train_ppo(pendulum, seed=0, total_timesteps=5000, config=TINY, progress=stop_early)
    assert seen[-1] < 5000


def test_training_is_deterministic_in_its_seed():
    observation = np.array([1.0, 0.0, 0.0], dtype=np.float32)
    actions = [
        train_ppo(pendulum, seed=seed, total_timesteps=128, config=TINY).predict(
            observation, deterministic=True
        )[0]
        for seed in (5, 5, 6)
    ]
    np.testing.assert_array_equal(actions[0], actions[1])
    assert not np.array_equal(actions[0], actions[2])


def test_learning_without_distribution_checks_changes_no_weight_and_puts_them_back(monkeypatch):
    """PPO learns with torch's distribution argument checks off (a cost per step, no number
    changed) and turns them back on after; with them forced on, the same weights."""
    import torch
    from torch.distributions import Distribution

    from peg_studio.learn.rl import ppo

    assert Distribution._validate_args  # torch's default, outside training
    unchecked = train_ppo(pendulum, seed=3, total_timesteps=128, config=TINY)
    assert Distribution._validate_args
    monkeypatch.setattr(ppo, "_unchecked_distributions", _checks_left_on)
    checked = train_ppo(pendulum, seed=3, total_timesteps=128, config=TINY)
    for a, b in zip(unchecked.policy.parameters(), checked.policy.parameters(), strict=True):
        assert torch.equal(a, b)


@contextlib.contextmanager
def _checks_left_on():
    yield


def test_config_rejects_nonsense():
    with pytest.raises(ConfigError, match="n_steps must be >= 1"):
        PPOConfig(n_steps=0)
    with pytest.raises(ConfigError, match="total_timesteps"):
        train_ppo(pendulum, seed=0, total_timesteps=0, config=TINY)


def test_metadata_round_trip_and_errors(tmp_path):
    model_path = tmp_path / "policy.zip"
    json_path = write_metadata(model_path, {"task": "car-2d", "seed": 1})
    assert json_path == tmp_path / "policy.json"
    assert read_metadata(model_path)["task"] == "car-2d"
    with pytest.raises(PegError, match="missing"):
        read_metadata(tmp_path / "other.zip")
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(PegError, match="not a PeG Studio policy"):
        read_metadata(tmp_path / "bad.zip")


# --- the car: training on either reward, metadata, rollouts -----------------------------


@pytest.fixture(scope="module")
def car_task():
    from peg_studio.tasks import load_task

    return load_task("car-2d")


@pytest.fixture(scope="module")
def tiny_car_policies(car_task, tmp_path_factory):
    """One tiny policy per reward source, trained for a few hundred steps."""
    from peg_studio.learn.car_reward import RewardFitConfig, fit_car_reward
    from peg_studio.learn.rl.ppo import (
        CarTrainingConfig,
        demonstration_starts,
        train_car_policy,
    )
    from peg_studio.sim.demonstrators import run_demonstrator
    from peg_studio.worlds import world_of

    env = car_task.make_env()
    drives = [
        run_demonstrator(env, world_of(env).make_demonstrator(name, env, seed), seed=seed)
        for seed, name in enumerate(["good", "bad"])
    ]
    model = fit_car_reward(
        drives, [0.9, 0.2], car_task, seed=0, config=RewardFitConfig(hidden=(16,), epochs=2)
    )
    out = tmp_path_factory.mktemp("policies")
    config = CarTrainingConfig(ppo=replace(TINY, normalize_reward=True), max_episode_steps=50)
    return {
        reward: train_car_policy(
            car_task,
            reward,
            reward_model=model if reward == "learned" else None,
            seed=1,
            total_timesteps=200,
            out_dir=out,
            config=config,
            provenance={"graph_weights": {"reach_goal": 1.0}},
            starts=demonstration_starts(drives),
        )
        for reward in ("learned", "expert")
    }


def test_car_policy_is_saved_beside_what_it_was_trained_on(tiny_car_policies, car_task):
    learned = tiny_car_policies["learned"]
    assert learned.name == "ppo_learned.pt" and learned.is_file()
    assert (learned.parent / "car_reward.pt").is_file()
    metadata = read_metadata(learned)
    assert metadata["task"] == "car-2d" and metadata["task_file_hash"] == car_task.file_hash
    assert metadata["reward"] == "learned" and metadata["reward_model"] == "car_reward.pt"
    assert metadata["seed"] == 1 and metadata["trained_timesteps"] >= 200
    assert metadata["training"]["max_episode_steps"] == 50
    assert metadata["training"]["demo_start_share"] == 0.5
    assert metadata["training"]["ppo"]["normalize_reward"] is True
    assert metadata["provenance"]["graph_weights"] == {"reach_goal": 1.0}
    assert set(metadata["versions"]) >= {"stable_baselines3", "torch", "gymnasium"}
    assert read_metadata(tiny_car_policies["expert"])["reward_model"] is None


def test_rollouts_are_reproducible_and_report_each_episode(tiny_car_policies, car_task):
    from peg_studio.learn.rl.ppo import rollout_policy

    for path in tiny_car_policies.values():
        first = rollout_policy(path, car_task, episodes=3, seed=5)
        again = rollout_policy(path, car_task, episodes=3, seed=5)
        assert len(first.success) == len(first.steps) == len(first.returns) == 3
        np.testing.assert_array_equal(first.returns, again.returns)
        assert np.all(first.steps <= 50) and np.all(first.steps >= 1)
        assert not np.any(first.success & first.violations)
        summary = first.summary()
        assert summary["episodes"] == 3
        assert summary["success_rate"] == pytest.approx(np.mean(first.success))
        assert summary["violation_rate"] == pytest.approx(np.mean(first.violations))
        assert summary["mean_return"] == pytest.approx(np.mean(first.returns))


def test_rollout_frames_draw_every_step(tiny_car_policies, car_task):
    from peg_studio.learn.rl.ppo import rollout_policy

    report = rollout_policy(tiny_car_policies["expert"], car_task, episodes=1, seed=0, frames=True)
    (canvases,) = report.frames
    assert len(canvases) == report.steps[0] + 1
    assert canvases[0].by_role("agent") and canvases[-1].by_role("goal")


def test_rollout_refuses_another_task(tiny_car_policies):
    from peg_studio.learn.rl.ppo import rollout_policy
    from peg_studio.tasks import load_task

    with pytest.raises(PegError, match="trained on task 'car-2d'"):
        rollout_policy(tiny_car_policies["expert"], load_task("grid-5x5"), episodes=1, seed=0)


def test_car_training_rejects_bad_requests(car_task, tmp_path):
    from peg_studio.learn.rl.ppo import train_car_policy

    with pytest.raises(ConfigError, match="unknown reward 'manual'"):
        train_car_policy(car_task, "manual", seed=0, total_timesteps=10, out_dir=tmp_path)
    with pytest.raises(ConfigError, match="needs a reward model"):
        train_car_policy(car_task, "learned", seed=0, total_timesteps=10, out_dir=tmp_path)
    from peg_studio.tasks import load_task

    with pytest.raises(ConfigError, match="'grid-5x5' is not a driving task"):
        train_car_policy(
            load_task("grid-5x5"), "expert", seed=0, total_timesteps=10, out_dir=tmp_path
        )


# --- a policy file from someone else never runs code -------------------------------------


class _WritesMarker:
    """A pickle whose loading creates the file `path` (what a hostile policy would do)."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


def _beside(policy, folder, name):
    """`policy`'s JSON and reward model copied into `folder`, for a policy file `name`."""
    import shutil

    folder.mkdir(exist_ok=True)
    shutil.copy(policy.with_suffix(".json"), (folder / name).with_suffix(".json"))
    shutil.copy(policy.parent / "car_reward.pt", folder / "car_reward.pt")
    return folder / name


def _hostile_sb3_zip(path, marker):
    """An SB3-shaped zip whose `data` part holds a pickled object with a side effect."""
    import base64
    import json
    import pickle
    import zipfile

    payload = base64.b64encode(pickle.dumps(_WritesMarker(marker))).decode()
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("data", json.dumps({"policy_class": {":serialized:": payload}}))
        archive.writestr("policy.pth", b"")


def test_an_sb3_zip_is_refused_without_running_its_pickles(tiny_car_policies, car_task, tmp_path):
    from peg_studio.cli import main
    from peg_studio.learn.rl.ppo import rollout_policy

    marker = tmp_path / "ran"
    policy = _beside(tiny_car_policies["learned"], tmp_path / "shared", "ppo_learned.zip")
    _hostile_sb3_zip(policy, marker)
    with pytest.raises(PegError, match="pickled objects, which run code when loaded"):
        rollout_policy(policy, car_task, episodes=1, seed=0)
    assert main(["replay", str(policy), "--task", "car-2d", "--episodes", "1"]) == 1
    assert not marker.exists()


def test_a_pt_with_a_pickle_is_refused_without_running_it(tiny_car_policies, car_task, tmp_path):
    import torch

    from peg_studio.learn.rl.ppo import rollout_policy

    marker = tmp_path / "ran"
    policy = _beside(tiny_car_policies["learned"], tmp_path / "shared", "ppo_learned.pt")
    torch.save({"weights": _WritesMarker(marker)}, policy)
    with pytest.raises(PegError, match="holds objects other than tensors, which could run code"):
        rollout_policy(policy, car_task, episodes=1, seed=0)
    assert not marker.exists()


def test_a_trusted_sb3_zip_of_ones_own_replays_as_the_weights_do(
    tiny_car_policies, car_task, tmp_path
):
    from peg_studio.learn.rl import ppo

    weights = tiny_car_policies["learned"]
    metadata = read_metadata(weights)
    config = ppo.CarTrainingConfig.from_json(metadata["training"])
    reward_model = ppo.CarRewardModel.load(weights.parent / "car_reward.pt")
    env = ppo.make_car_env(car_task, "learned", reward_model=reward_model, config=config)
    own = _beside(weights, tmp_path / "mine", "ppo_learned.zip")
    ppo._load_policy(weights, metadata, env, config).save(own)
    with pytest.raises(PegError, match="--trust"):
        ppo.rollout_policy(own, car_task, episodes=2, seed=3)
    trusted = ppo.rollout_policy(own, car_task, episodes=2, seed=3, trust=True)
    rebuilt = ppo.rollout_policy(weights, car_task, episodes=2, seed=3)
    np.testing.assert_array_equal(trusted.returns, rebuilt.returns)


def test_rollout_names_a_policy_built_for_other_spaces(tiny_car_policies, car_task, tmp_path):
    """A policy whose JSON says it was built for other shapes is refused before its weights load."""
    import json

    from peg_studio.learn.rl.ppo import rollout_policy

    policy = _beside(tiny_car_policies["learned"], tmp_path, "ppo_learned.pt")
    (tmp_path / "ppo_learned.pt").write_bytes(tiny_car_policies["learned"].read_bytes())
    description = json.loads(policy.with_suffix(".json").read_text())
    description["spaces"]["observation_shape"] = [3]
    policy.with_suffix(".json").write_text(json.dumps(description))
    with pytest.raises(PegError, match=r"built for spaces .*\[3\].*train it again"):
        rollout_policy(policy, car_task, episodes=1, seed=0)


def test_rollout_names_weights_that_are_not_the_described_policy(
    tiny_car_policies, car_task, tmp_path
):
    """Tensors of another network under a policy's name get one line, not a torch traceback."""
    import torch

    from peg_studio.learn.rl.ppo import rollout_policy

    policy = _beside(tiny_car_policies["learned"], tmp_path, "ppo_learned.pt")
    torch.save({"layer.weight": torch.zeros(2, 2)}, policy)
    with pytest.raises(PegError, match="not the weights of the policy its JSON describes"):
        rollout_policy(policy, car_task, episodes=1, seed=0)
