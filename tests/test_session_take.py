"""The take state machine: every transition, the refused ones, and what each writes to the file."""

from __future__ import annotations

import pytest
from session_helpers import STILL_GRID_INTO_HOLE as INTO_HOLE
from session_helpers import STILL_GRID_TO_GOAL as TO_GOAL
from session_helpers import still_grid_task

from peg_studio.errors import TakeError
from peg_studio.session import read_session
from peg_studio.session.take import Take, TakeState

BACK_AND_FORTH = [(0, 1), (0, 0)] * 3


@pytest.fixture(scope="module")
def task(tmp_path_factory):
    return still_grid_task(tmp_path_factory.mktemp("task"))


@pytest.fixture
def take(task, tmp_path):
    env = task.make_env()
    yield Take(tmp_path, task=task, env=env, seed=0, operator="tester", input_device="keyboard")
    env.close()


def walk(take, cells):
    """Step the take to each cell in turn (each a neighbour of the last)."""
    for cell in cells:
        take.step(take.env.unwrapped.action_towards(cell), raw={"clicked_cell": list(cell)})


def test_a_take_starts_records_and_stops_with_the_outcome_derived(take):
    assert take.state is TakeState.READY and take.steps == 0
    take.start()
    assert take.state is TakeState.RECORDING and take.active and take.path.exists()
    walk(take, BACK_AND_FORTH)
    session = take.stop()
    assert take.state is TakeState.SAVED and not take.active and take.session is session
    assert session.steps == take.steps == 6 and session.outcome == "stopped"
    assert read_session(take.path).outcome == "stopped"


def test_the_episode_ending_at_the_goal_ends_the_take_goal_reached(take):
    take.start()
    walk(take, TO_GOAL)
    assert take.state is TakeState.EPISODE_OVER and not take.active
    with pytest.raises(TakeError, match="its episode ended: stop"):
        take.step(0)
    assert take.stop().outcome == "goal_reached"


def test_the_episode_ending_in_a_hole_ends_the_take_with_a_hard_violation(take):
    take.start()
    walk(take, INTO_HOLE)
    assert take.state is TakeState.EPISODE_OVER
    assert take.stop().outcome == "hard_violation"


def test_pause_and_resume_neither_lose_nor_duplicate_a_step(take):
    take.start()
    walk(take, BACK_AND_FORTH[:2])
    take.pause()
    assert take.state is TakeState.PAUSED
    with pytest.raises(TakeError, match="cannot step a take that is paused: resume"):
        take.step(0)
    take.resume()
    walk(take, BACK_AND_FORTH[2:5])
    take.toggle_pause()
    assert take.state is TakeState.PAUSED
    take.toggle_pause()
    walk(take, BACK_AND_FORTH[5:])
    take.stop()
    session = read_session(take.path)
    assert session.steps == 6
    cells = [take.env.unwrapped.state_to_cell(int(obs)) for obs in session.observations]
    assert cells == [(0, 0), *BACK_AND_FORTH]  # every step once, in order
    assert [pause.step for pause in session.pauses] == [3, 6]
    assert all(pause.resumed_at is not None for pause in session.pauses)


def test_a_lost_device_pauses_the_take_until_it_is_back(take):
    take.start()
    walk(take, BACK_AND_FORTH[:1])
    take.device_lost()
    assert take.state is TakeState.DEVICE_LOST and take.active
    with pytest.raises(TakeError, match="plug the input device back in"):
        take.resume()
    with pytest.raises(TakeError, match="cannot step"):
        take.step(0)
    take.device_lost()  # a second notice changes nothing
    take.device_back()
    assert take.state is TakeState.RECORDING
    take.device_back()
    assert take.state is TakeState.RECORDING
    walk(take, BACK_AND_FORTH[1:2])
    session = take.stop()
    assert session.steps == 2 and [pause.step for pause in session.pauses] == [2]
    assert session.pauses[0].resumed_at is not None


def test_the_persons_pause_outlasts_the_device(take):
    """Paused by hand, a device that comes and goes does not resume the take; resuming
    while the device is gone waits for it."""
    take.start()
    take.pause()
    take.device_lost()
    assert take.state is TakeState.PAUSED
    take.resume()
    assert take.state is TakeState.DEVICE_LOST
    take.pause()  # pausing by hand while the device is gone
    take.device_back()
    assert take.state is TakeState.PAUSED
    take.resume()
    assert take.state is TakeState.RECORDING
    walk(take, BACK_AND_FORTH[:1])
    session = take.stop()
    assert session.steps == 1 and len(session.pauses) == 1  # one pause in the file throughout


def test_a_take_started_without_its_device_waits_for_it(take):
    take.device_lost()
    assert take.state is TakeState.READY
    take.start()
    assert take.state is TakeState.DEVICE_LOST
    take.device_back()
    walk(take, BACK_AND_FORTH[:1])
    session = take.stop()
    assert session.steps == 1 and [pause.step for pause in session.pauses] == [1]


@pytest.mark.parametrize("state", ["recording", "paused", "device_lost", "episode_over"])
def test_a_take_is_discarded_from_every_state_that_can_end(take, state):
    take.start()
    if state == "episode_over":
        walk(take, INTO_HOLE)
    else:
        walk(take, BACK_AND_FORTH[:1])
        {"paused": take.pause, "device_lost": take.device_lost}.get(state, lambda: None)()
    assert take.state.value == state
    session = take.discard()
    assert take.state is TakeState.DISCARDED and session.outcome == "discarded"
    assert read_session(take.path).outcome == "discarded"


def test_a_take_stopped_while_paused_keeps_its_pause_open(take):
    take.start()
    walk(take, BACK_AND_FORTH[:2])
    take.pause()
    session = take.stop()
    assert session.steps == 2 and session.pauses[-1].resumed_at is None


@pytest.mark.parametrize(
    ("state", "call", "message"),
    [
        ("ready", "step", "cannot step a take that is ready: start"),
        ("ready", "pause", "cannot pause a take that is ready: start"),
        ("ready", "resume", "cannot resume a take that is ready"),
        ("ready", "stop", "cannot stop a take that is ready: start"),
        ("ready", "discard", "cannot discard a take that is ready"),
        ("recording", "start", "cannot start a take that is recording"),
        ("recording", "resume", "cannot resume a take that is recording"),
        ("paused", "pause", "cannot pause a take that is paused: resume"),
        ("paused", "start", "cannot start a take that is paused"),
        ("episode_over", "pause", "its episode ended: stop"),
        ("episode_over", "resume", "its episode ended"),
        ("saved", "start", "it is over: start a new take"),
        ("saved", "step", "it is over"),
        ("saved", "stop", "cannot stop a take that is saved"),
        ("saved", "discard", "cannot discard a take that is saved"),
        ("discarded", "stop", "cannot stop a take that is discarded"),
        ("discarded", "toggle_pause", "cannot pause a take that is discarded"),
    ],
)
def test_a_transition_the_state_does_not_allow_is_refused_and_changes_nothing(
    take, state, call, message
):
    if state != "ready":
        take.start()
    if state == "paused":
        take.pause()
    elif state == "episode_over":
        walk(take, INTO_HOLE)
    elif state == "saved":
        take.stop()
    elif state == "discarded":
        take.discard()
    steps = take.steps
    with pytest.raises(TakeError, match=message):
        getattr(take, call)(*([0] if call == "step" else []))
    assert take.state.value == state and take.steps == steps


def test_a_take_that_has_not_started_has_no_observation_nor_file(take):
    for name in ("observation", "info", "path"):
        with pytest.raises(TakeError, match="has not started: start"):
            getattr(take, name)
    take.start()
    assert take.env.unwrapped.state_to_cell(int(take.observation)) == (0, 0)
    assert take.info["params"] == {"T_goal": 8.0}
