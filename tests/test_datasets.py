"""Sessions to a Minari dataset and back, through the CLI as a user runs it; Minari's
datasets folder is a temporary one (MINARI_DATASETS_PATH)."""

import json
import sys
from pathlib import Path

import minari
import numpy as np
import pytest
from session_helpers import record_grid_session

from peg_studio.cli import main
from peg_studio.datasets import export_minari
from peg_studio.errors import DependencyError
from peg_studio.learn.scoring import score_paths
from peg_studio.session import read_session

EXAMPLES = Path(__file__).resolve().parents[1] / "assets" / "examples"
GRID_8 = sorted(str(p) for p in EXAMPLES.glob("grid-8x8-*.pegs"))
CAR = sorted(str(p) for p in EXAMPLES.glob("car-2d-synthetic*.pegs"))


@pytest.fixture(autouse=True)
def datasets_folder(tmp_path, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    return tmp_path / "minari"


def ranking(paths):
    scored = score_paths(paths).sessions
    return [(line.score, line.rank, {k: v[0] for k, v in line.specs.items()}) for line in scored]


@pytest.mark.parametrize(
    "sessions,task,dataset_id",
    [
        (GRID_8, "grid-8x8", "peg_studio/grid-8x8/human-v0"),
        (CAR, "car-2d", "peg_studio/car-2d/demo-v0"),
    ],
)
def test_export_then_import_keeps_every_score_and_rank(
    sessions, task, dataset_id, tmp_path, capsys
):
    assert main(["export", "minari", *sessions, "--dataset-id", dataset_id]) == 0
    assert f"wrote {dataset_id} ({len(sessions)} episodes)" in capsys.readouterr().out
    dataset = minari.load_dataset(dataset_id)
    assert dataset.total_episodes == len(sessions)
    ours = dataset.storage.metadata["peg_studio"]
    assert ours["task"] == task and ours["weighting"] == "manual DAG"
    assert [spec["name"] for spec in ours["specs"]] == list(json.loads(json.dumps(ours))["weights"])
    max_steps = dataset.recover_environment().unwrapped.max_steps
    for episode, path in zip(dataset.iterate_episodes(), sessions, strict=True):
        session = read_session(path)
        assert len(episode.observations) == session.steps + 1 == len(episode.actions) + 1
        assert np.allclose(episode.observations, session.observations)
        assert np.array_equal(episode.rewards, session.rewards)
        ended = episode.terminations[-1] or episode.truncations[-1]
        assert ended and not (episode.terminations[:-1].any() or episode.truncations[:-1].any())
        # every example take ran until its env ended it: terminated, unless at its time limit
        by_env = session.steps < max_steps
        assert episode.terminations[-1] == by_env and episode.truncations[-1] == (not by_env)
        for name, values in session.signals.items():
            assert np.array_equal(episode.infos["signals"][name], values)
    about = list(dataset.storage.get_episode_metadata(dataset.episode_indices))
    assert [a["session"] for a in about] == [Path(p).name for p in sessions]
    assert sorted(int(a["rank"]) for a in about) == sorted(r for _, r, _ in ranking(sessions))

    out = tmp_path / "imported"
    assert main(["import", "minari", dataset_id, "--task", task, "--out", str(out)]) == 0
    imported = sorted(str(p) for p in out.glob("*.pegs"))
    assert len(imported) == len(sessions)
    order = {read_session(p).input_device: p for p in imported}
    in_order = [order[f"minari:{dataset_id}#{i}"] for i in range(len(sessions))]
    assert ranking(in_order) == ranking(sessions)
    assert [read_session(p).operator for p in in_order] == [
        read_session(p).operator for p in sessions
    ]


def test_recover_environment_builds_the_recorded_env_and_replays_an_episode():
    export_minari(GRID_8, "peg_studio/grid-8x8/human-v0")
    dataset = minari.load_dataset("peg_studio/grid-8x8/human-v0")
    env = dataset.recover_environment()
    assert env.unwrapped.nrow == 8 and env.unwrapped.slip == 0.2
    (about,) = dataset.storage.get_episode_metadata([1])
    episode = dataset[1]
    observation, _ = env.reset(seed=int(about["seed"]))
    seen = [observation]
    for action in episode.actions:
        seen.append(env.step(int(action))[0])
    assert seen == list(episode.observations)


def test_a_take_stopped_mid_episode_ends_truncated_and_a_learned_reward_is_used(tmp_path):
    stopped = record_grid_session(tmp_path / "s", stop_after=3)
    assert stopped.incomplete
    export_minari(
        [stopped.path],
        "peg_studio/grid-5x5/stopped-v0",
        include_incomplete=True,
        reward=lambda signals: -signals["d_goal"],
    )
    (episode,) = minari.load_dataset("peg_studio/grid-5x5/stopped-v0").iterate_episodes()
    assert list(episode.terminations) == [False] * 3
    assert list(episode.truncations) == [False, False, True]
    assert np.array_equal(episode.rewards, -stopped.signals["d_goal"][1:])


def test_an_incompatible_task_is_refused_in_one_line(capsys):
    export_minari(GRID_8, "peg_studio/grid-8x8/human-v0")
    assert main(["import", "minari", "peg_studio/grid-8x8/human-v0", "--task", "car-2d"]) == 1
    error = capsys.readouterr().err.strip()
    assert error.startswith("peg-studio: error: the dataset's observation space Discrete(64)")
    assert "\n" not in error


def test_an_episode_the_task_env_does_not_reproduce_is_left_out(tmp_path, capsys):
    export_minari(GRID_8, "peg_studio/grid-8x8/human-v0")
    task = (Path(__file__).resolve().parents[1] / "assets" / "tasks" / "grid-8x8.toml").read_text()
    other = tmp_path / "grid-8x8-slippery.toml"
    other.write_text(task.replace("slip = 0.2", "slip = 0.9"))  # same spaces, other moves
    out = tmp_path / "imported"
    status = main(
        [
            "import",
            "minari",
            "peg_studio/grid-8x8/human-v0",
            "--task",
            str(other),
            "--out",
            str(out),
        ]
    )
    err = capsys.readouterr().err
    assert status == 1 and "not imported: the task's env departs from the episode at step" in err
    assert len(list(out.glob("*.pegs"))) == 4 - err.count("not imported")


def test_a_dataset_that_is_not_here_says_how_to_get_it(capsys):
    assert main(["import", "minari", "nobody/nothing-v0", "--task", "grid-8x8"]) == 1
    error = capsys.readouterr().err
    assert "no Minari dataset 'nobody/nothing-v0' here" in error
    assert "minari download nobody/nothing-v0" in error and "MINARI_DATASETS_PATH" in error


def test_an_existing_dataset_is_not_overwritten(capsys):
    export_minari(GRID_8, "peg_studio/grid-8x8/human-v0")
    assert main(["export", "minari", *GRID_8, "--dataset-id", "peg_studio/grid-8x8/human-v0"]) == 1
    assert "already exists" in capsys.readouterr().err


def test_without_minari_the_command_names_the_extra(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "minari", None)
    with pytest.raises(DependencyError):
        export_minari(GRID_8, "peg_studio/grid-8x8/human-v0")
    assert main(["export", "minari", *GRID_8, "--dataset-id", "peg_studio/x-v0"]) == 1
    error = capsys.readouterr().err.strip()
    assert error == (
        "peg-studio: error: Minari datasets need the minari extra: pip install 'peg-studio[minari]'"
    )


def test_export_with_a_reward_model_writes_its_rewards(tmp_path, capsys):
    import torch

    from peg_studio.learn.car_reward_model import CarRewardModel, build_network

    torch.manual_seed(0)
    model = CarRewardModel(
        features=("x", "y"),
        low=np.array([0.0, 0.0]),
        high=np.array([30.0, 25.0]),
        input_mean=np.array([0.5, 0.4]),
        input_std=np.array([0.3, 0.2]),
        hidden=(8,),
        network=build_network(2, (8,)),
        fit_info={"seed": 0},
    )
    saved = model.save(tmp_path / "car_reward.pt")
    args = ["export", "minari", *CAR, "--dataset-id", "peg_studio/car-2d/learned-v0"]
    assert main([*args, "--reward-model", str(saved)]) == 0
    dataset = minari.load_dataset("peg_studio/car-2d/learned-v0")
    assert dataset.storage.metadata["peg_studio"]["rewards"] == "learned"
    episode = dataset[0]
    signals = read_session(CAR[0]).signals
    points = np.column_stack([signals["x"][1:], signals["y"][1:]])
    assert np.allclose(episode.rewards, CarRewardModel.load(saved).predict(points))
