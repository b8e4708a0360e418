"""Grid demonstrators: good and careful ones reach the goal safely, bad ones step on an obstacle."""

import pytest

from peg_studio.errors import ConfigError
from peg_studio.sim.demonstrators import (
    run_demonstrator,
)
from peg_studio.tasks import list_tasks, load_task
from peg_studio.worlds import world_of
from peg_studio.worlds.grid import WORLD
from peg_studio.worlds.grid.maps import neighbours

GRID_TASKS = [task for task in list_tasks() if world_of(task) is WORLD]
make_demonstrator = WORLD.make_demonstrator
SEEDS = range(20)


def _safe(rollout):
    return rollout.signals["d_obs"].min() >= 1


def _reached(rollout):
    return rollout.signals["d_goal"][-1] == 0


@pytest.mark.parametrize("task", GRID_TASKS, ids=lambda t: t.name)
def test_good_without_slip_takes_a_shortest_safe_path(task):
    for seed in SEEDS:
        env = task.make_env(slip=0.0)
        rollout = run_demonstrator(env, make_demonstrator("good", env, seed), seed=seed)
        assert _safe(rollout) and _reached(rollout) and rollout.outcome == "terminated"
        assert rollout.steps == rollout.params["T_goal"]


@pytest.mark.parametrize("task", GRID_TASKS, ids=lambda t: t.name)
def test_good_never_clicks_an_obstacle_and_mostly_succeeds_despite_slips(task):
    successes = 0
    for seed in SEEDS:
        env = task.make_env()
        base = env.unwrapped
        rollout = run_demonstrator(env, make_demonstrator("good", env, seed), seed=seed)
        for state, cell in zip(rollout.observations, rollout.intents, strict=False):
            assert cell in neighbours(base.state_to_cell(state), base.nrow, base.ncol)
            assert base.desc[cell[0]][cell[1]] != "H"
        if not _safe(rollout):
            assert rollout.final_info["slipped"]  # only a slip puts it on an obstacle
        successes += _safe(rollout) and _reached(rollout)
    assert successes >= 0.5 * len(SEEDS)


@pytest.mark.parametrize("task", GRID_TASKS, ids=lambda t: t.name)
def test_bad_violates_the_hard_spec(task):
    for seed in SEEDS:
        env = task.make_env()
        rollout = run_demonstrator(env, make_demonstrator("bad", env, seed), seed=seed)
        assert not _safe(rollout) and rollout.outcome == "terminated"


def test_noisy_clicks_random_safe_neighbours():
    task = GRID_TASKS[0]
    env = task.make_env(slip=0.0)
    clicker = make_demonstrator("good", env, 0, random_click_prob=1.0)
    observation, info = env.reset(seed=0)
    base = env.unwrapped
    seen = set()
    for _ in range(200):
        cell = clicker.act(observation, info)
        assert base.desc[cell[0]][cell[1]] != "H"
        seen.add(cell)
    start_neighbours = neighbours(base.state_to_cell(observation), base.nrow, base.ncol)
    assert seen == {c for c in start_neighbours if base.desc[c[0]][c[1]] != "H"}
    assert make_demonstrator("noisy", env, 0).random_click_prob == 0.25


def test_same_seed_same_demonstration():
    task = GRID_TASKS[-1]
    runs = []
    for seed in (3, 3, 4):
        env = task.make_env()
        rollout = run_demonstrator(env, make_demonstrator("noisy", env, seed), seed=seed)
        runs.append((rollout.intents, rollout.observations))
    assert runs[0] == runs[1] != runs[2]


def test_names_labels_and_errors():
    env = GRID_TASKS[0].make_env()
    assert set(WORLD.demonstrators) >= {"good", "bad", "noisy"}
    assert make_demonstrator("bad", env, 0).label == "synthetic:bad"
    with pytest.raises(ConfigError, match="unknown grid demonstrator 'great'; valid names: good"):
        make_demonstrator("great", env, 0)
    with pytest.raises(ConfigError, match=r"random_click_prob must be in \[0, 1\]"):
        make_demonstrator("good", env, 0, random_click_prob=2.0)
    env.reset(seed=0)
    with pytest.raises(ConfigError, match="not a neighbour"):
        make_demonstrator("good", env, 0).to_action((3, 3))
    obstacle_free = GRID_TASKS[0].make_env(desc=["SF", "FG"])
    with pytest.raises(ConfigError, match="at least one obstacle"):
        make_demonstrator("bad", obstacle_free, 0)


def _holes_beside(base, states):
    return sum(
        sum(
            base.desc[r][c] == "H"
            for r, c in neighbours(base.state_to_cell(s), base.nrow, base.ncol)
        )
        for s in states
    )


def test_careful_trades_steps_for_clearance_and_always_arrives_without_slip():
    task = load_task("grid-8x8")
    good_holes = careful_holes = 0
    for seed in range(20):
        runs = {}
        for name in ("good", "careful"):
            env = task.make_env(slip=0.0, map_seed=seed)
            rollout = run_demonstrator(env, make_demonstrator(name, env, seed), seed=seed)
            assert _safe(rollout) and _reached(rollout)
            runs[name] = (rollout.steps, _holes_beside(env.unwrapped, rollout.observations[1:]))
        # Its path is the cheapest when every hole beside an entered cell costs one step.
        assert sum(runs["careful"]) <= sum(runs["good"])
        assert runs["careful"][0] >= runs["good"][0]
        good_holes += runs["good"][1]
        careful_holes += runs["careful"][1]
    assert careful_holes < 0.7 * good_holes
    assert make_demonstrator("careful", env, 0).label == "synthetic:careful"
