"""The recording loop of the Record scene and `peg-studio record`: frames, buttons, takes."""

from __future__ import annotations

import pytest
from session_helpers import STILL_GRID_INTO_HOLE, STILL_GRID_TO_GOAL, still_grid_task

from peg_studio.errors import PegError, TakeError
from peg_studio.input.base import InputSource
from peg_studio.input.control import ControlState
from peg_studio.input.controllers import make_controller
from peg_studio.input.hotplug import DeviceNotice
from peg_studio.recording import Limit, Recording, Violation, spec_limits
from peg_studio.session import read_session
from peg_studio.session.take import TakeState
from peg_studio.tasks import load_task

LOST = DeviceNotice("removed", "Wheel unplugged: recording paused.", pause=True)
BACK = DeviceNotice("added", "Wheel is back: recording.", resume=True)


class Frames(InputSource):
    """Plays control states, one per tick, then finishes; device notices come through `handle`."""

    def __init__(self, env, controls=()) -> None:
        super().__init__("fake", make_controller(env))
        self.controls = list(controls)
        self.resets = 0
        self.closed = False

    def play(self, *controls: ControlState) -> None:
        self.controls.extend(controls)

    def reset(self, observation, info) -> None:
        self.resets += 1

    def handle(self, events):
        return list(events)  # the test hands notices in directly

    def next_frame(self, observation, info):
        if not self.controls:
            return None
        control = self.controls.pop(0)
        return self.frame(control, control.to_raw())

    def close(self) -> None:
        self.closed = True


def click(cell) -> ControlState:
    return ControlState(clicked_cell=cell)


def press(*buttons: str) -> ControlState:
    return ControlState(buttons=frozenset(buttons))


class Jobs:
    """A background that runs nothing until told: `finish()` ends every job started so far."""

    def __init__(self) -> None:
        self.jobs: list[Job] = []

    def __call__(self, doing, work):
        self.jobs.append(Job(work))
        return self.jobs[-1]

    def finish(self) -> None:
        for job in self.jobs:
            job.wait()


class Job:
    def __init__(self, work) -> None:
        self.work, self.running, self.result, self.failure = work, True, None, None

    def wait(self, timeout_s: float = 0.0) -> None:
        if self.running:
            try:
                self.result = self.work()
            except PegError as error:
                self.failure = str(error)
            self.running = False


@pytest.fixture(scope="module")
def task(tmp_path_factory):
    return still_grid_task(tmp_path_factory.mktemp("task"))


@pytest.fixture
def make(task, tmp_path):
    recordings = []

    def make_recording(*controls, background=None, seed=0):
        env = task.make_env()
        source = Frames(env, controls)
        changes: list[bool] = []
        recording = Recording(
            task,
            env,
            source,
            tmp_path / "sessions",
            seed=seed,
            operator="tester",
            background=background,
            on_env_change=changes.append,
        )
        recording.changes = changes
        recordings.append(recording)
        return recording

    yield make_recording
    for recording in recordings:
        recording.close()


def run(recording, ticks: int | None = None) -> None:
    """Tick until the source is empty (or `ticks` times)."""
    for _ in range(ticks if ticks is not None else len(recording.source.controls)):
        recording.tick()


def test_before_a_take_the_reset_is_shown_and_the_first_move_starts_one(make):
    recording = make(press("pause"), click((0, 1)), click((0, 2)))
    assert recording.status is TakeState.READY and recording.take is None
    assert recording.monitor.values[0] is not None  # the panel shows the start state
    run(recording, 1)
    assert recording.take is None  # a pause before any take does nothing
    run(recording, 1)
    assert recording.status is TakeState.RECORDING and recording.steps == 1  # the click counted
    assert recording.source.resets == 1  # the take starts where the source was reset
    run(recording, 1)
    assert recording.steps == 2 and recording.changes == [True, False, False]
    assert recording.notice.startswith("Recording to ")


def test_record_starts_a_take_without_a_move(make):
    recording = make(press("record"), press(), click((0, 1)))
    run(recording, 2)
    assert recording.status is TakeState.RECORDING and recording.steps == 0
    run(recording, 1)
    assert recording.steps == 1


def test_buttons_pause_resume_stop_and_the_next_take_has_the_next_seed(make):
    recording = make(
        press("record"),
        click((0, 1)),
        ControlState(buttons=frozenset({"pause"}), clicked_cell=(0, 2)),  # pauses, not stepped
        click((0, 2)),  # paused: not stepped
        ControlState(buttons=frozenset({"pause"}), clicked_cell=(0, 2)),  # resumes and steps
        press("confirm"),
        click((0, 3)),  # not next to the start, where the next take begins: no move
    )
    run(recording)
    first = recording.take
    assert first.state is TakeState.SAVED and recording.seed == 1
    session = read_session(first.path)
    assert session.steps == 2 and session.seed == 0 and session.outcome == "stopped"
    assert [pause.step for pause in session.pauses] == [2]
    assert recording.notice == f"Saved {first.path.name}: stopped"  # said once
    recording.source.play(press("record"), click((1, 0)))
    run(recording)
    assert recording.take is not first and recording.take.seed == 1 and recording.steps == 1
    assert recording.source.resets == 2  # the env was reset for the new take: the source too


def test_discard_keeps_the_file_marked_discarded(make):
    recording = make(click((0, 1)), press("discard"))
    run(recording)
    assert recording.status is TakeState.DISCARDED
    assert read_session(recording.take.path).outcome == "discarded"
    assert recording.notice.startswith("Discarded: ")


@pytest.mark.parametrize(
    ("cells", "outcome"),
    [(STILL_GRID_TO_GOAL, "goal_reached"), (STILL_GRID_INTO_HOLE, "hard_violation")],
)
def test_the_episode_ending_saves_the_take_with_its_outcome(make, cells, outcome):
    recording = make(*[click(cell) for cell in cells])
    run(recording)
    assert recording.status is TakeState.SAVED
    assert recording.take.session.outcome == outcome
    assert recording.notice.endswith("(the episode ended)")
    assert recording.monitor.verdict.hard_violated == (outcome == "hard_violation")


def test_the_input_finishing_saves_the_take(make):
    recording = make(click((0, 1)))
    run(recording, 2)
    assert recording.status is TakeState.SAVED
    assert recording.notice.endswith("stopped (the input finished)")


def test_back_leaves_the_rest_of_the_tick_to_the_caller(make):
    recording = make(click((0, 1)), ControlState(buttons=frozenset({"back", "pause"})))
    run(recording, 1)
    assert recording.tick() == {"back", "pause"}
    assert recording.status is TakeState.RECORDING  # the pause was not applied


def test_a_lost_device_pauses_until_it_is_back_and_the_banner_says_so(make):
    recording = make(click((0, 1)), click((0, 2)), click((0, 2)))
    run(recording, 1)
    recording.handle([LOST])
    assert recording.status is TakeState.DEVICE_LOST and recording.notice == LOST.message
    run(recording, 1)
    assert recording.steps == 1  # not stepped while the device is gone
    recording.notice_left = 0.0
    assert recording.banners() == (
        "",
        "Input device lost: recording paused. Plug it back in to resume.",
    )
    recording.handle([BACK])
    run(recording, 1)
    assert recording.status is TakeState.RECORDING and recording.steps == 2


def test_hold_pauses_only_a_recording_take(make):
    recording = make(click((0, 1)))
    recording.hold()
    assert recording.take is None
    run(recording, 1)
    recording.hold()
    assert recording.status is TakeState.PAUSED


def test_the_take_time_is_sim_time_where_steps_have_a_period_else_the_persons(make, tmp_path):
    grid = make(click((0, 1)))
    grid.advance(5.0)
    assert grid.elapsed_s == 0.0  # nothing recording yet
    run(grid, 1)
    grid.advance(1.5)
    assert grid.elapsed_s == 1.5
    task = load_task("car-2d")
    env = task.make_env()
    source = Frames(env, [ControlState(throttle=1.0)] * 3)
    car = Recording(task, env, source, tmp_path / "car", seed=0, operator="tester")
    run(car, 3)
    car.advance(10.0)
    assert car.elapsed_s == pytest.approx(0.3)  # 3 steps of 0.1 s
    car.close()


def test_in_the_background_a_take_opens_and_closes_while_the_loop_goes_on(make):
    jobs = Jobs()
    recording = make(click((0, 1)), click((0, 2)), press("confirm"), background=jobs)
    run(recording, 1)
    assert recording.starting and recording.status is TakeState.READY
    assert recording.tick() == frozenset() and len(recording.source.controls) == 2  # waits
    jobs.finish()
    assert recording.poll() is None
    assert not recording.starting and recording.steps == 1  # the first move, once the file is open
    run(recording, 2)
    assert recording.status is TakeState.SAVED and recording.notice.startswith("Saving ")
    assert recording.active is False and recording.seed == 1
    jobs.finish()
    assert recording.poll() is None and recording.notice.startswith("Saved ")
    assert recording.take.state is TakeState.SAVED


def test_a_take_that_fails_to_open_leaves_the_recording_ready(make, tmp_path):
    jobs = Jobs()
    recording = make(click((0, 1)), background=jobs)
    recording.folder = tmp_path / "a-file"
    recording.folder.write_text("not a folder")
    run(recording, 1)
    jobs.finish()
    assert "cannot create the session folder" in recording.poll()
    assert recording.status is TakeState.READY and not recording.starting


def test_close_saves_a_recording_take_and_discards_one_still_opening(make):
    recording = make(click((0, 1)))
    run(recording, 1)
    recording.close()
    assert recording.take.state is TakeState.SAVED and recording.source.closed
    assert read_session(recording.take.path).steps == 1
    opening = make(click((0, 1)), background=Jobs())
    run(opening, 1)
    opening.close()  # the file gets opened, but the take never began
    assert opening.take.state is TakeState.DISCARDED


def test_saving_or_discarding_without_a_take_is_refused(make):
    recording = make(click((0, 1)), press("confirm"))
    with pytest.raises(TakeError, match="no take to save: start one"):
        recording.stop()
    run(recording)
    assert recording.status is TakeState.SAVED and recording.seed == 1
    with pytest.raises(TakeError, match="no take to discard"):
        recording.discard()
    assert recording.seed == 1  # a refused end moves nothing on


def test_every_take_starts_on_a_move_from_rest_and_the_move_is_its_first_step(make):
    stop_moving = ControlState(buttons=frozenset({"confirm"}), clicked_cell=(0, 2))
    recording = make(click((0, 1)), stop_moving, click((0, 1)), press(), click((1, 0)))
    run(recording, 3)
    first = recording.take
    assert first.state is TakeState.SAVED and recording.ready  # the click right after: ignored
    run(recording, 1)
    assert recording.take is first and recording.source.resets == 2  # reset for the next take
    run(recording, 1)  # a move after the controls were at rest starts the second take
    second = recording.take
    assert second is not first and recording.status is TakeState.RECORDING
    assert recording.steps == 1 and second.seed == 1
    assert recording.source.resets == 2  # the take starts where the source was reset
    assert read_session(second.path).signals["y"][1] == 1.0  # the move was its first step


def test_the_end_of_a_take_says_why_it_ended_and_which_hard_spec_broke_when(make):
    recording = make(*[click(cell) for cell in STILL_GRID_INTO_HOLE])
    run(recording)
    end = recording.last_end
    assert end.session is recording.take.session and end.session.outcome == "hard_violation"
    assert end.ended_by == "episode"
    assert end.violations == (Violation("avoid_obstacles", 3, recording.take_seconds),)
    assert end.values[0] is not None and end.values[0] < 0
    run(recording, 0)
    recording.source.play(press(), click((0, 1)), press("confirm"))
    run(recording)
    assert recording.last_end.ended_by == "operator" and recording.last_end.violations == ()
    recording.source.play(press(), click((0, 1)), press("discard"))
    run(recording)
    assert recording.last_end.ended_by == "discarded"
    recording.source.play(press(), click((0, 1)))
    run(recording, 3)
    assert recording.last_end.ended_by == "input"


def test_the_limits_of_the_car_s_hard_specs_are_its_clearance_and_its_workspace():
    task = load_task("car-2d")
    limits = {spec.name: spec_limits(spec.parsed) for spec in task.specs}
    assert limits["avoid_obstacles"] == (Limit("d_obs", 3.0, keep_above=True),)
    assert limits["stay_in_workspace"] == (
        Limit("x", 0.0, True),
        Limit("x", 30.0, False),
        Limit("y", 0.0, True),
        Limit("y", 25.0, False),
    )
    assert limits["reach_goal"] == ()  # eventually: no geometry to keep
