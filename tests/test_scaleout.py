"""Scale-out on Dask: the same units give the same results on a LocalCluster (started here)
as in one process, progress comes as units finish, a killed worker's unit is rerun."""

import json
import os
import sys
from pathlib import Path

import pytest
from distributed import LocalCluster

from peg_studio import scaleout
from peg_studio.cli import main
from peg_studio.errors import DependencyError
from peg_studio.experiments.grid import run_grid_sweep
from peg_studio.learn.scoring import score_paths
from peg_studio.scaleout import ScaleOut, run_units

EXAMPLES = Path(__file__).resolve().parents[1] / "assets" / "examples"
GRID_8 = sorted(str(p) for p in EXAMPLES.glob("grid-8x8-*.pegs"))


@pytest.fixture(scope="module")
def scheduler():
    """A two-worker cluster, one thread each, for the tests that pass --scheduler."""
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    ) as cluster:
        yield cluster.scheduler_address


def square_after_marking(value, marks):
    """A unit that leaves a file saying which process ran it."""
    Path(marks, f"{value}-{os.getpid()}").touch()
    return value * value


def die_once_then_square(value, marker):
    """The first run of unit 3 kills its worker process outright (as an OOM kill would)."""
    if value == 3 and not Path(marker).exists():
        Path(marker).touch()
        os._exit(1)
    return value * value


def test_units_on_a_cluster_give_the_local_results_in_order(scheduler, tmp_path):
    units = [(value, str(tmp_path)) for value in range(8)]
    seen = []
    cluster = ScaleOut(scheduler=scheduler)
    results = run_units(
        square_after_marking,
        units,
        cluster,
        progress=lambda done, total, message: seen.append((done, total)),
    )
    assert results == run_units(square_after_marking, units) == [v * v for v in range(8)]
    assert seen == [(done, 8) for done in range(1, 9)]  # one report per finished unit
    pids = {int(mark.name.split("-")[1]) for mark in tmp_path.iterdir()}
    assert os.getpid() in pids and len(pids) >= 2  # the cluster's runs were elsewhere


def test_one_unit_asked_to_run_on_a_cluster_runs_there(scheduler, tmp_path):
    assert run_units(square_after_marking, [(5, str(tmp_path))], ScaleOut(scheduler=scheduler)) == [
        25
    ]
    (mark,) = tmp_path.iterdir()
    assert int(mark.name.split("-")[1]) != os.getpid()
    assert run_units(square_after_marking, [], ScaleOut(scheduler=scheduler)) == []


def test_a_worker_killed_mid_run_has_its_unit_rerun_with_the_same_result(scheduler, tmp_path):
    marker = tmp_path / "killed"
    units = [(value, str(marker)) for value in range(6)]
    results = run_units(die_once_then_square, units, ScaleOut(scheduler=scheduler))
    assert marker.exists()  # a worker did die
    assert results == [v * v for v in range(6)]


def test_score_on_a_cluster_is_identical_to_the_local_run(scheduler):
    local = score_paths([EXAMPLES]).as_json()
    assert score_paths([EXAMPLES], workers=ScaleOut(scheduler=scheduler)).as_json() == local


def test_the_score_command_on_a_local_cluster(capsys):
    assert main(["score", str(EXAMPLES), "--format", "json"]) == 0
    local = json.loads(capsys.readouterr().out)
    assert main(["score", str(EXAMPLES), "--format", "json", "--cluster", "local:1"]) == 0
    assert json.loads(capsys.readouterr().out) == local


def test_learn_by_scheduler_address_writes_the_same_files(scheduler, tmp_path):
    assert main(["learn", *GRID_8, "--out", str(tmp_path / "here")]) == 0
    there = tmp_path / "there"
    assert main(["learn", *GRID_8, "--out", str(there), "--scheduler", scheduler]) == 0
    for name in ("graph.json", "scores.csv"):
        assert (there / name).read_bytes() == (tmp_path / "here" / name).read_bytes()


def test_the_grid_sweep_on_a_cluster_matches_the_local_sweep(scheduler):
    settings = {"sizes": (5,), "slips": (0.2,), "seeds": (0, 1), "demos": 2, "trials": 5}
    settings["methods"] = ("optimal", "manual")
    alone = run_grid_sweep(**settings)
    spread = run_grid_sweep(**settings, workers=ScaleOut(scheduler=scheduler))

    def outcome(result):  # everything but the wall-clock seconds of each method
        evaluations = {name: method.evaluation for name, method in result.methods.items()}
        return result.seed, result.demo_outcomes, result.optimal_probability, evaluations

    assert [outcome(r) for r in spread] == [outcome(r) for r in alone]


@pytest.mark.slow  # four tiny car experiments: each worker imports torch and SB3
def test_the_multi_seed_car_experiment_on_a_cluster_matches_the_local_run(scheduler):
    from peg_studio.commands.experiment import car_seed
    from peg_studio.learn.car_reward import RewardFitConfig
    from peg_studio.learn.rl.ppo import CarTrainingConfig, PPOConfig

    tiny = {
        "demos": 2,
        "bad": 1,
        "timesteps": 64,
        "test_episodes": 1,
        "reward_config": RewardFitConfig(hidden=(8,), epochs=1),
        "training": CarTrainingConfig(
            ppo=PPOConfig(n_envs=1, n_steps=32, batch_size=32, n_epochs=1, net_arch=(8,)),
            max_episode_steps=20,
        ),
    }
    units = [({**tiny, "seed": seed},) for seed in (0, 1)]

    def timeless(result):  # the result without its wall-clock times, at any depth
        if not isinstance(result, dict):
            return result
        return {k: timeless(v) for k, v in result.items() if not k.endswith("seconds")}

    local = [timeless(r) for r in run_units(car_seed, units)]
    spread = [timeless(r) for r in run_units(car_seed, units, ScaleOut(scheduler=scheduler))]
    assert spread == local and local[0] != local[1]


def test_without_dask_the_option_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(DependencyError, match=r"pip install 'peg-studio\[dask\]'"):
        run_units(abs, [(-1,), (-2,)], ScaleOut(cluster=1))


def test_an_unreachable_scheduler_is_one_line(capsys, monkeypatch):
    monkeypatch.setattr(scaleout, "CONNECT_TIMEOUT_S", 1)
    status = main(["score", str(EXAMPLES), "--scheduler", "tcp://127.0.0.1:9"])
    assert status == 1
    error = capsys.readouterr().err.strip()
    assert error.startswith(
        "peg-studio: error: cannot reach the Dask scheduler at tcp://127.0.0.1:9"
    )
    assert "\n" not in error


@pytest.mark.parametrize("text", ["local", "local:0", "remote:2", "local:x"])
def test_a_bad_cluster_is_a_usage_error(text, capsys):
    assert main(["score", str(EXAMPLES), "--cluster", text]) == 2
    assert "expected local:N such as local:4" in capsys.readouterr().err


def test_scheduler_and_cluster_exclude_each_other(capsys):
    args = ["score", str(EXAMPLES), "--cluster", "local:1", "--scheduler", "tcp://h:1"]
    assert main(args) == 2
    assert "not allowed with argument" in capsys.readouterr().err
