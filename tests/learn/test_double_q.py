"""Modified Double Q-learning: termination, penalty, payments, starts, determinism, files."""

from dataclasses import replace

import numpy as np
import pytest

from peg_studio.errors import Cancelled, ConfigError, PegError
from peg_studio.learn.rl.double_q import (
    DoubleQConfig,
    QPolicy,
    plan_on_experience,
    train_double_q,
)
from peg_studio.learn.rl.model import TabularModel

LEFT, RIGHT = 0, 1


def corridor(length=5, slip=0.0, obstacle=None):
    """States 0..length-1 in a row, start 0, goal at the right end; moves left/right."""
    t = np.zeros((length, 2, length))
    for s in range(length):
        for a, target in ((LEFT, max(s - 1, 0)), (RIGHT, min(s + 1, length - 1))):
            other = max(s - 1, 0) if a == RIGHT else min(s + 1, length - 1)
            t[s, a, target] += 1.0 - slip
            t[s, a, other] += slip
    obstacles = frozenset() if obstacle is None else frozenset({obstacle})
    for s in {length - 1} | obstacles:
        t[s] = 0.0
        t[s, :, s] = 1.0
    return TabularModel(t, 0, length - 1, obstacles)


def test_learns_to_walk_to_the_rewarded_goal():
    model = corridor()
    rewards = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
    policy = train_double_q(
        model, rewards, rng=np.random.default_rng(0), config=DoubleQConfig(episodes=300)
    )
    assert policy.actions[:4].tolist() == [RIGHT] * 4


def test_first_visit_payment_stops_farming_a_rewarded_pair():
    """Rewards rise towards the goal (4). Paid on every visit, bouncing between 2 and 3 is worth
    0.6 or 0.7 per step, more than the goal's 1.0 once; paid once, or as progress, the goal wins.
    The paper's learner: gamma 0.8, a constant learning rate 0.1, steps free, no planning at the
    end (planned with the cut-off rule, farming until the step cap is a failure)."""
    model = corridor()
    rewards = np.array([0.0, 0.5, 0.6, 0.7, 1.0])
    config = {
        "episodes": 2000,
        "max_steps": 30,
        "reward_scale": None,
        "gamma": 0.8,
        "alpha": 0.1,
        "alpha_power": 0.0,
        "step_cost": 0.0,
        "plan_min_visits": None,
    }
    every = train_double_q(
        model,
        rewards,
        rng=np.random.default_rng(1),
        config=DoubleQConfig(reward_mode="every_visit", **config),
    )
    first = train_double_q(
        model,
        rewards,
        rng=np.random.default_rng(1),
        config=DoubleQConfig(reward_mode="first_visit", **config),
    )
    progress = train_double_q(
        model,
        rewards,
        rng=np.random.default_rng(1),
        config=DoubleQConfig(reward_mode="progress", **config),
    )
    assert every.actions[3] == LEFT  # back to 2, forever
    assert first.actions[1:4].tolist() == [RIGHT] * 3
    assert progress.actions[1:4].tolist() == [RIGHT] * 3


def test_the_penalty_teaches_to_avoid_an_obstacle_and_ends_episodes():
    # Start in the middle of 0..6: the obstacle 1 on the left, the goal 6 on the right; the
    # reward next to the obstacle (0.9) outweighs the goal's unless violations cost.
    t = corridor(7, obstacle=1).transitions
    model = TabularModel(t, 3, 6, frozenset({1}))
    rewards = np.array([0.0, 0.0, 0.9, 0.0, 0.0, 0.0, 0.5])
    config = DoubleQConfig(episodes=1500, max_steps=20, reward_scale=None, penalty=50.0)
    policy = train_double_q(model, rewards, rng=np.random.default_rng(2), config=config)
    assert policy.actions[2] == RIGHT  # never step onto the obstacle at 1
    assert policy.q[2, LEFT] < -10
    assert policy.episode_lengths.max() <= 20


def test_a_violation_takes_back_the_progress_made_and_every_step_costs():
    """Paid as progress, an episode returns the reward of the state it ends in less the start's
    (an obstacle worth `penalty` below the worst state), less `step_cost` per step; with
    `demo_start_fraction` 1 every episode starts from a given demonstration state."""
    t = corridor(5, obstacle=0).transitions
    model = TabularModel(t, 2, 4, frozenset({0}))
    rewards = np.array([0.0, 0.5, 0.2, 0.6, 1.0])
    config = DoubleQConfig(episodes=300, max_steps=500, reward_scale=None, penalty=10.0)
    plain = train_double_q(model, rewards, rng=np.random.default_rng(3), config=config)
    ends = plain.episode_returns + config.step_cost * plain.episode_lengths
    np.testing.assert_allclose(np.unique(ends.round(9)), [-10.2, 0.8])
    from_demo = train_double_q(
        model,
        rewards,
        rng=np.random.default_rng(3),
        config=DoubleQConfig(
            episodes=300, max_steps=500, reward_scale=None, penalty=10.0, demo_start_fraction=1.0
        ),
        start_states=[3, 4],  # the goal is terminal: never a start
    )
    ends = from_demo.episode_returns + config.step_cost * from_demo.episode_lengths
    np.testing.assert_allclose(np.unique(ends.round(9)), [-10.6, 0.4])


def experience(*steps, n_states=5, n_actions=2):
    """Encoded transitions and their rewards from (state, action, next, reward, times)."""
    transitions, rewards = [], []
    for state, action, nxt, reward, times in steps:
        transitions += [(state * n_actions + action) * (n_states + 1) + nxt] * times
        rewards += [reward] * times
    return np.array(transitions, dtype=np.int64), np.array(rewards)


def test_planning_on_experience_removes_a_stale_loop():
    """Corridor 0-1-2-3-4 (goal 4), every step experienced 40 times, each costing 1 and the goal
    paying 10; learned values that loop 1 <-> 2 (left at 2, right at 1, both stale at 50) give
    way to the values of the experienced model: right everywhere."""
    steps = [(s, RIGHT, s + 1, 10.0 - 1.0 if s == 3 else -1.0, 40) for s in range(4)]
    steps += [(s, LEFT, max(s - 1, 0), -1.0, 40) for s in range(4)]
    stale = np.zeros((5, 2))
    stale[1, RIGHT] = stale[2, LEFT] = 50.0
    assert stale.argmax(axis=1)[2] == LEFT
    terminal = np.array([False] * 4 + [True])
    planned = plan_on_experience(*experience(*steps), stale, terminal, 0.9)
    assert planned.argmax(axis=1)[:4].tolist() == [RIGHT] * 4
    assert planned[3, RIGHT] == pytest.approx(9.0)  # the goal ends it: nothing after
    assert planned[2, RIGHT] == pytest.approx(-1.0 + 0.9 * 9.0)


def test_planning_averages_the_experienced_outcomes_and_trusts_only_known_pairs():
    """State 0's RIGHT went to 1 three times and slipped into the obstacle 0 ... (here: state 4,
    terminal, paying -20) once: its value is the mean over what happened. A pair tried fewer
    than `min_visits` times keeps its learned value."""
    steps = [(0, RIGHT, 1, 2.0, 3), (0, RIGHT, 4, -20.0, 1), (1, RIGHT, 4, 7.0, 1)]
    learned = np.full((5, 2), -3.0)
    terminal = np.array([False] * 4 + [True])
    planned = plan_on_experience(*experience(*steps), learned, terminal, 0.5)
    assert planned[1, RIGHT] == pytest.approx(7.0)
    assert planned[0, RIGHT] == pytest.approx((3 * (2.0 + 0.5 * 7.0) - 20.0) / 4)
    assert planned[2, LEFT] == -3.0  # never tried: as learned
    known = plan_on_experience(*experience(*steps), learned, terminal, 0.5, min_visits=2)
    assert known[1, RIGHT] == -3.0  # tried once: not trusted
    assert known[0, RIGHT] == pytest.approx((3 * (2.0 + 0.5 * -3.0) - 20.0) / 4)


def test_training_ends_with_both_tables_planned_unless_switched_off():
    model = corridor(slip=0.2)
    rewards = np.linspace(0, 1, 5)
    planned = train_double_q(
        model, rewards, rng=np.random.default_rng(4), config=DoubleQConfig(episodes=200)
    )
    plain = train_double_q(
        model,
        rewards,
        rng=np.random.default_rng(4),
        config=DoubleQConfig(episodes=200, plan_min_visits=None),
    )
    np.testing.assert_array_equal(planned.q_a, planned.q_b)
    assert not np.array_equal(plain.q_a, plain.q_b)
    assert planned.actions[:4].tolist() == [RIGHT] * 4
    np.testing.assert_array_equal(planned.episode_returns, plain.episode_returns)


def test_an_episode_cut_off_at_the_step_cap_plans_as_a_violation():
    """One step per episode from 0: every step is cut off. Planned, it is worth what a violation
    is (the obstacle at `min(0, min R) - penalty`, less the start's 0, less the step cost);
    without `cap_fails`, its progress (0.25 for RIGHT) less the step cost."""
    config = DoubleQConfig(
        episodes=50, max_steps=1, reward_scale=None, demo_start_fraction=0.0, plan_min_visits=1
    )
    rewards = np.linspace(0, 1, 5)
    cut = train_double_q(corridor(), rewards, rng=np.random.default_rng(5), config=config)
    np.testing.assert_allclose(cut.q_a[0], [-51.0, -51.0])
    kept = train_double_q(
        corridor(),
        rewards,
        rng=np.random.default_rng(5),
        config=replace(config, cap_fails=False),
    )
    assert kept.q_a[0, RIGHT] == pytest.approx(0.25 - 1.0)  # state 1 never acted from: 0


def test_start_states_outside_the_model_are_refused():
    with pytest.raises(ConfigError, match=r"start_states must lie in 0\.\.4"):
        train_double_q(corridor(), np.zeros(5), rng=np.random.default_rng(0), start_states=[1, 9])


def test_same_seed_same_tables_and_another_seed_differs():
    model = corridor(slip=0.2)
    rewards = np.linspace(0, 1, 5)
    config = DoubleQConfig(episodes=200)
    a = train_double_q(model, rewards, rng=np.random.default_rng(7), config=config)
    b = train_double_q(model, rewards, rng=np.random.default_rng(7), config=config)
    c = train_double_q(model, rewards, rng=np.random.default_rng(8), config=config)
    np.testing.assert_array_equal(a.q_a, b.q_a)
    np.testing.assert_array_equal(a.q_b, b.q_b)
    assert not np.array_equal(a.q_a, c.q_a)


def test_epsilon_decays_linearly_to_its_floor():
    config = DoubleQConfig(episodes=100, epsilon_decay_fraction=0.5)
    assert config.epsilon(0) == 1.0
    assert config.epsilon(25) == pytest.approx(0.525)
    assert config.epsilon(50) == pytest.approx(0.05)
    assert config.epsilon(99) == pytest.approx(0.05)


def test_save_and_load_round_trip(tmp_path):
    model = corridor()
    policy = train_double_q(
        model,
        np.linspace(0, 1, 5),
        rng=np.random.default_rng(0),
        config=DoubleQConfig(episodes=50),
    )
    policy = QPolicy(
        policy.q_a,
        policy.q_b,
        policy.config,
        policy.episode_returns,
        policy.episode_lengths,
        {"task": "corridor"},
    )
    path = policy.save(tmp_path / "policy")
    loaded = QPolicy.load(path)
    np.testing.assert_array_equal(loaded.q, policy.q)
    assert loaded.config == policy.config
    assert loaded.metadata == {"task": "corridor"}
    with pytest.raises(PegError, match="peg-studio train"):
        QPolicy.load(tmp_path / "missing.npz")


def test_progress_can_cancel():
    with pytest.raises(Cancelled):
        train_double_q(
            corridor(),
            np.zeros(5),
            rng=np.random.default_rng(0),
            config=DoubleQConfig(episodes=500),
            progress=lambda done, total, message: done < 10,
        )


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ({"reward_mode": "shaping"}, "progress, first_visit, every_visit"),
        ({"episodes": 0}, "episodes"),
        ({"gamma": 1.5}, "gamma"),
        ({"penalty": -5}, "positive"),
        ({"step_cost": -1}, "step_cost"),
        ({"alpha_power": -0.5}, "alpha_power"),
        ({"demo_start_fraction": 1.5}, "demo_start_fraction"),
        ({"reward_scale": 0.0}, "reward_scale"),
        ({"plan_min_visits": 0}, "plan_min_visits"),
    ],
)
def test_bad_config_is_a_clear_error(settings, message):
    with pytest.raises(ConfigError, match=message):
        DoubleQConfig(**settings)


def test_rewards_of_the_wrong_shape_are_rejected():
    with pytest.raises(ConfigError, match=r"expected \(5,\)"):
        train_double_q(corridor(), np.zeros(3), rng=np.random.default_rng(0))


class _WritesMarker:
    """A pickle whose loading creates the file `path` (what a hostile policy would do)."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


def test_a_policy_npz_holding_pickles_is_refused_without_running_them(tmp_path):
    marker = tmp_path / "ran"
    hostile = np.array([_WritesMarker(marker)], dtype=object)
    np.savez(
        tmp_path / "policy.npz",
        q_a=hostile,
        q_b=hostile,
        episode_returns=hostile,
        episode_lengths=hostile,
    )
    (tmp_path / "policy.json").write_text('{"config": {}}')
    with pytest.raises(PegError, match="is not a Double-Q policy file: Object arrays cannot"):
        QPolicy.load(tmp_path / "policy.npz")
    assert not marker.exists()
