"""Every registered world, checked through the registry alone: a new world is tested by
being listed in `WORLD_PACKAGES`."""

import fnmatch
import warnings

import gymnasium
import pytest
from gymnasium.utils.env_checker import check_env

from peg_studio.errors import ConfigError
from peg_studio.experiments.demonstrations import record_synthetic
from peg_studio.tasks import list_tasks
from peg_studio.worlds import all_worlds, env_ids, register_envs, world_of
from peg_studio.worlds.training import TrainRequest, train_policy

WORLDS = {world.name: world for world in all_worlds()}
TINY_BUDGET = {"episodes": 20, "timesteps": 128}
"""The smallest useful amount of training per budget unit (seconds, not minutes)."""


def tasks_of(world):
    return [task for task in list_tasks() if world_of(task) is world]


@pytest.fixture(params=list(WORLDS), scope="module")
def world(request):
    return WORLDS[request.param]


@pytest.fixture(scope="module")
def sessions(world, tmp_path_factory):
    """One recorded session per demonstrator of the world, on its first task."""
    task = tasks_of(world)[0]
    env = task.make_env()
    folder = tmp_path_factory.mktemp(world.name)
    recorded = record_synthetic(task, env, list(world.demonstrators), seed=0, out_dir=folder)
    env.close()
    return task, recorded


def test_names_and_env_ids_are_unique():
    assert len(WORLDS) == len(all_worlds())
    assert len(set(env_ids())) == len(env_ids())


def test_its_envs_are_registered_and_pass_the_checker(world):
    register_envs()
    for env_id, entry_point in world.envs.items():
        assert gymnasium.spec(env_id).entry_point == entry_point
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            env = gymnasium.make(env_id)
            check_env(env.unwrapped)
        assert world_of(env) is world and world_of(env.unwrapped) is world
        real_time = getattr(env.unwrapped, "step_seconds", None) is not None
        assert world.turn_based != real_time, "turn-based worlds have no control period"
        env.close()


def test_it_has_task_files_and_they_load(world):
    tasks = tasks_of(world)
    assert tasks, f"no task file in assets/tasks uses the {world.name} world"
    assert all(task.env_id in world.envs for task in tasks)


def test_every_demonstrator_plays_an_episode(world, sessions):
    """The module's recorded sessions are the episodes: one whole one per demonstrator."""
    task, recorded = sessions
    env = task.make_env()
    for name, session in zip(world.demonstrators, recorded, strict=True):
        demonstrator = world.make_demonstrator(name, env, seed=0)
        assert demonstrator.label == f"synthetic:{name}" == session.operator
        assert session.steps >= 1 and set(session.signals) == set(env.unwrapped.SIGNALS)
    with pytest.raises(ConfigError, match="valid names"):
        world.make_demonstrator("no-such-demonstrator", env, seed=0)
    env.close()


def test_demonstrations_are_sessions_with_their_raw_device_values(world, sessions):
    task, recorded = sessions
    assert [session.operator for session in recorded] == [
        f"synthetic:{name}" for name in world.demonstrators
    ]
    assert all(session.steps >= 1 and session.task_name == task.name for session in recorded)
    assert all(len(session.raw) == session.steps for session in recorded)


def test_the_recipe_trains_evaluates_and_replays_on_a_tiny_budget(world, sessions, tmp_path):
    task, recorded = sessions
    assert "learned" in world.reward_sources and world.budget.unit in TINY_BUDGET
    request = TrainRequest(seed=0, budget=TINY_BUDGET[world.budget.unit])
    trained = train_policy(task, recorded, request, tmp_path)
    assert fnmatch.fnmatch(trained.path.name, world.policy_glob)
    assert all((tmp_path / name).is_file() for name in trained.written)
    assert {"success_rate", "violation_rate", "mean_return"} <= set(trained.evaluation)
    assert trained.evaluation["mean_steps"] >= 1 and trained.graph_edges is not None
    rollouts = world.recipe.rollouts(task, trained.path, episodes=2, seed=0, frames=True)
    assert len(rollouts.success) == len(rollouts.frames) == 2
    drawn = [len(frames) - 1 for frames in rollouts.frames]
    assert drawn == list(rollouts.steps)  # the start and every step
    assert rollouts.y_up == bool(getattr(task.make_env().unwrapped, "world_y_up", False))
    preview = world.recipe.reward_preview(task, recorded, TrainRequest())
    assert (preview is not None) == world.previews_rewards
