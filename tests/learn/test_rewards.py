"""LfD-STL ramp rewards, checked on hand-worked demonstrations."""

import numpy as np
import pytest

from peg_studio.errors import ConfigError
from peg_studio.learn.rewards import ramp, ramp_rewards


def test_ramp_ends_at_the_score():
    np.testing.assert_allclose(ramp(0.6, 3), [0.2, 0.4, 0.6])
    np.testing.assert_allclose(ramp(-1.0, 2), [-0.5, -1.0])
    np.testing.assert_allclose(ramp(0.9, 1), [0.9])


def test_states_on_no_demonstration_get_zero():
    rewards = ramp_rewards([[0, 1, 2, 3]], [1.0], 6)
    np.testing.assert_allclose(rewards, [0.25, 0.5, 0.75, 1.0, 0.0, 0.0])


def test_mean_over_the_demonstrations_through_a_state():
    # State 0: (0.6/3 + 1.0/2) / 2; state 3 only on the second demo: its last ramp value.
    rewards = ramp_rewards([[0, 1, 2], [0, 3]], [0.6, 1.0], 5)
    np.testing.assert_allclose(rewards, [0.35, 0.4, 0.6, 1.0, 0.0])


def test_a_revisited_state_keeps_its_last_visit():
    # Demo 0 -> 1 -> 0 -> 2 (L = 4): state 0 seen at t = 0 and t = 2, kept at t = 2.
    rewards = ramp_rewards([[0, 1, 0, 2]], [0.8], 3)
    np.testing.assert_allclose(rewards, [0.6, 0.4, 0.8])


def test_a_negative_score_gives_a_falling_ramp():
    rewards = ramp_rewards([[2, 1]], [-0.4], 3)
    np.testing.assert_allclose(rewards, [0.0, -0.4, -0.2])


@pytest.mark.parametrize(
    ("demos", "scores", "message"),
    [
        ([[0, 1]], [0.5, 0.5], "one score each"),
        ([[0, 7]], [0.5], "another map"),
        ([[]], [0.5], "at least one state"),
        ([[0]], [float("nan")], "finite"),
    ],
)
def test_bad_input_is_a_clear_error(demos, scores, message):
    with pytest.raises(ConfigError, match=message):
        ramp_rewards(demos, scores, 4)
