"""The grid world: exact transition table, sampled dynamics, signals, clicks and drawing."""

import math

import pytest

from peg_studio.errors import ConfigError
from peg_studio.sim.canvas import RecordingCanvas
from peg_studio.worlds.grid.env import GridWorldEnv

# States: row-major, 4 columns. Obstacles at 5 (1, 1), 11 (2, 3), 12 (3, 0); goal 15.
DESC = ("SFFF", "FHFF", "FFFH", "HFFG")


def test_transition_rows_sum_to_one_and_merge_duplicates():
    env = GridWorldEnv(desc=DESC, slip=0.4)
    for state in range(env.n_states):
        for action in range(env.n_actions):
            outcomes = env.P[state][action]
            assert math.isclose(sum(p for p, *_ in outcomes), 1.0)
            nexts = [nxt for _, nxt, *_ in outcomes]
            assert len(nexts) == len(set(nexts))


def test_transition_table_values():
    env = GridWorldEnv(desc=DESC, slip=0.4)
    # Top-left corner, action left: off-grid stays put (intended 0.6, slips left and up 0.1 each).
    corner = {nxt: p for p, nxt, _, _ in env.P[0][0]}
    assert corner == pytest.approx({0: 0.8, 1: 0.1, 4: 0.1})
    # Beside the goal, action right: the goal with 0.6 + 0.1, reward 1, terminal.
    beside = {nxt: (p, reward, done) for p, nxt, reward, done in env.P[14][2]}
    assert beside[15] == (pytest.approx(0.7), 1.0, True)
    assert beside[13] == (pytest.approx(0.1), 0.0, False)
    assert beside[14] == (pytest.approx(0.1), 0.0, False)  # down is off the grid
    assert beside[10] == (pytest.approx(0.1), 0.0, False)
    # Slipping onto an obstacle terminates with reward 0.
    assert {nxt: done for _, nxt, _, done in env.P[4][2]}[5] is True
    # Obstacles and the goal are absorbing.
    assert env.P[5][1] == [(1.0, 5, 0.0, True)]
    assert env.P[15][3] == [(1.0, 15, 0.0, True)]


def test_no_slip_is_deterministic():
    env = GridWorldEnv(desc=DESC, slip=0.0)
    assert env.P[0][2] == [(1.0, 1, 0.0, False)]


@pytest.mark.parametrize("state,action", [(0, 0), (6, 3), (14, 2), (9, 1)])
def test_sampled_transitions_match_the_table(state, action):
    env = GridWorldEnv(desc=DESC, slip=0.4)
    env.reset(seed=1234 + state)
    samples = 4000
    counts: dict[int, int] = {}
    for _ in range(samples):
        env.state = state
        nxt, *_ = env.step(action)
        counts[nxt] = counts.get(nxt, 0) + 1
    expected = {nxt: p for p, nxt, _, _ in env.P[state][action]}
    assert set(counts) <= set(expected)
    for nxt, p in expected.items():
        sd = math.sqrt(samples * p * (1 - p))
        assert abs(counts.get(nxt, 0) - samples * p) <= 4.5 * sd + 1, (nxt, counts, expected)


def test_signals_and_params():
    env = GridWorldEnv(desc=DESC, slip=0.0)
    _, info = env.reset(seed=0)
    assert info["signals"] == {"d_obs": 2.0, "d_goal": 6.0, "t": 0.0, "x": 0.0, "y": 0.0}
    assert info["params"] == {"T_goal": 6.0}
    _, reward, terminated, truncated, info = env.step(2)  # right to (0, 1), beside (1, 1)
    assert (reward, terminated, truncated) == (0.0, False, False)
    assert info["signals"] == {"d_obs": 1.0, "d_goal": 5.0, "t": 1.0, "x": 1.0, "y": 0.0}
    _, _, terminated, _, info = env.step(1)  # down into the obstacle
    assert terminated and info["signals"]["d_obs"] == 0.0


def test_without_obstacles_d_obs_is_rows_plus_cols():
    env = GridWorldEnv(desc=("SFF", "FFG"), slip=0.0)
    _, info = env.reset(seed=0)
    assert info["signals"]["d_obs"] == 5.0
    assert env.shortest_path_length == 3


def test_shortest_path_length_goes_around_obstacles():
    env = GridWorldEnv(desc=("SFF", "HHF", "GFF"))
    assert env.shortest_path_length == 6


def test_reaching_the_goal_pays_one_and_terminates():
    env = GridWorldEnv(desc=("SG",), slip=0.0)
    env.reset(seed=0)
    state, reward, terminated, truncated, _ = env.step(2)
    assert (state, reward, terminated, truncated) == (env.goal_state, 1.0, True, False)


def test_stepping_on_after_the_end_stays_put_like_the_table():
    env = GridWorldEnv(desc=("SG",), slip=0.0)
    env.reset(seed=0)
    env.step(2)
    state, reward, terminated, _, _ = env.step(0)
    assert (state, reward, terminated) == (env.goal_state, 0.0, True)
    assert env.P[env.goal_state][0] == [(1.0, env.goal_state, 0.0, True)]


def test_truncation_at_max_steps():
    env = GridWorldEnv(desc=("SFF", "FFG"), slip=0.0, max_steps=3)
    env.reset(seed=0)
    flags = [env.step(0)[2:4] for _ in range(3)]  # pushing into the left wall
    assert flags == [(False, False), (False, False), (False, True)]


def test_action_towards_clicked_neighbours():
    env = GridWorldEnv(desc=DESC, slip=0.0)
    env.reset(seed=0)
    assert env.action_towards((0, 1)) == 2
    assert env.action_towards((1, 0)) == 1
    assert env.action_towards((0, 0)) is None
    assert env.action_towards((1, 1)) is None  # diagonal
    env.step(2)
    assert env.action_towards((0, 0)) == 0
    env.step(2)
    env.step(1)
    assert env.action_towards((0, 2)) == 3


def test_generated_map_comes_from_map_seed_not_episode_seed():
    env = GridWorldEnv(nrow=8, ncol=8, obstacle_density=0.2, map_seed=5)
    again = GridWorldEnv(nrow=8, ncol=8, obstacle_density=0.2, map_seed=5)
    assert env.desc == again.desc and len(env.obstacle_states) == 12
    env.reset(seed=1)
    assert env.desc == again.desc


@pytest.mark.parametrize(
    "config,message",
    [
        ({"slip": 1.0}, r"slip must be in \[0, 1\)"),
        ({"slip": "high"}, "slip: expected a number"),
        ({"max_steps": 0}, "max_steps"),
        ({"sizee": 3}, "unknown key 'sizee'; valid keys: desc, nrow"),
        ({"obstacle_density": 0.95, "nrow": 4, "ncol": 4}, "lower the density"),
    ],
)
def test_bad_config_is_a_clear_error(config, message):
    with pytest.raises(ConfigError, match=message):
        GridWorldEnv(**config)


def test_bad_action_is_a_clear_error():
    env = GridWorldEnv(desc=DESC)
    env.reset(seed=0)
    with pytest.raises(ConfigError, match=r"0\.\.3"):
        env.step(7)


def test_draw_describes_cells_trail_and_agent():
    env = GridWorldEnv(desc=DESC, slip=0.0)
    env.reset(seed=0)
    env.step(1)
    canvas = RecordingCanvas()
    env.draw(canvas)
    assert env.world_bounds == (0.0, 0.0, 4.0, 4.0)
    assert len(canvas.by_role("obstacle")) == 3
    assert canvas.by_role("goal")[0].args == (3.0, 3.0, 1.0, 1.0)
    assert canvas.by_role("trail")[0].args == (((0.5, 0.5), (0.5, 1.5)),)
    (agent,) = canvas.by_role("agent")
    assert agent.kind == "circle" and agent.args[:2] == (0.5, 1.5)


def test_state_cell_round_trip():
    env = GridWorldEnv(nrow=3, ncol=5, obstacle_density=0.0)
    for state in range(env.n_states):
        assert env.cell_to_state(*env.state_to_cell(state)) == state
    assert env.state_to_cell(7) == (1, 2)
    assert env.observation_space.n == 15 and env.action_space.n == 4
