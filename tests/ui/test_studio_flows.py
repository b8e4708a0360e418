"""End to end, headless: record by clicking / keyboard / a fake wheel, save, review, graph."""

from peg_studio.input.fake import FakeBackend, FakeJoystick
from peg_studio.session import read_session
from peg_studio.session.take import TakeState
from peg_studio.ui.graph import GraphScene
from peg_studio.ui.home import HomeScene
from peg_studio.ui.record import RecordScene
from peg_studio.ui.review import ReviewScene


def _safe_neighbour(env):
    """A neighbouring cell of the agent that is no obstacle, preferring the goal's direction."""
    unwrapped = env.unwrapped
    row, col = unwrapped.state_to_cell(unwrapped.state)
    goal_row, goal_col = unwrapped.state_to_cell(unwrapped.goal_state)
    options = [(row + 1, col), (row, col + 1), (row - 1, col), (row, col - 1)]
    options.sort(key=lambda cell: abs(cell[0] - goal_row) + abs(cell[1] - goal_col))
    for cell in options:
        inside = 0 <= cell[0] < unwrapped.nrow and 0 <= cell[1] < unwrapped.ncol
        if inside and unwrapped.cell_to_state(*cell) not in unwrapped.obstacle_states:
            return cell
    raise AssertionError("the agent is boxed in")


def _find_in_review_and_graph(driver, saved):
    """From Home: the saved take is scored in Review, replays faithfully, and is in the graph
    (an incomplete take, stopped before its episode ended, is not learned from)."""
    driver.play([{"click": "home.review"}])
    driver.settle()
    review = driver.scene
    assert isinstance(review, ReviewScene)
    index = next(i for i, row in enumerate(review.table.rows) if row["entry"].path == saved.path)
    assert set(review.table.rows[index]) >= {f"rho:{name}" for name in review.task.spec_names}
    driver.play([{"click": f"review.sessions.row.{index}"}])
    driver.settle()
    assert review.selected_entry.path == saved.path
    assert review.playback is not None and review.playback.steps == saved.steps
    assert review.playback.diverges_at is None
    driver.play([{"key": "end"}, {"click": "review.sessions.sort.score"}])
    assert review.position == saved.steps and review.table.sort_key == "score"

    driver.play([{"click": "review.graph"}])
    driver.settle()
    graph = driver.scene
    assert isinstance(graph, GraphScene)
    assert [panel.title.split(" ")[0] for panel in graph.result["panels"]] == ["Learned", "Manual"]
    learned_from = [row["name"] for row in graph.result["rows"]]
    assert (saved.path.stem in learned_from) != saved.incomplete


def test_grid_recorded_by_clicking_is_saved_scored_reviewed_and_graphed(studio):
    driver = studio("grid-5x5")
    driver.play([{"key": "r", "after": 2}])
    record = driver.scene
    assert isinstance(record, RecordScene)
    recording = record.recording
    for _ in range(12):  # towards the goal until the episode ends
        if recording.status not in (TakeState.READY, TakeState.RECORDING):
            break
        driver.play([{"cell": list(_safe_neighbour(record.env))}], tail_frames=8)
        driver.settle()  # the first click opens the take's file in a job
    assert recording.status in (TakeState.RECORDING, TakeState.SAVED)
    assert recording.monitor.values[0] is not None
    if recording.status is TakeState.RECORDING:
        driver.play([{"key": "return"}])
    assert recording.status is TakeState.SAVED
    driver.settle()  # the file is closed in a job thread
    assert recording.notice.startswith("Saved ")
    saved = read_session(recording.take.path)
    assert saved.steps >= 1 and saved.operator == "tester" and saved.input_device == "keyboard"

    assert record.summary is recording.last_end  # the first Esc closes the take's summary
    driver.play([{"key": "escape"}])
    assert driver.scene is record and record.summary is None
    driver.play([{"key": "escape"}])
    driver.settle()
    home = driver.scene
    assert isinstance(home, HomeScene)
    mine = [row for row in home.table.rows if row["entry"].path == recording.take.path]
    assert len(mine) == 1 and mine[0]["score"] is not None and mine[0]["rank"] >= 1
    assert any(row["entry"].example for row in home.table.rows)  # the bundled examples show too

    _find_in_review_and_graph(driver, saved)


def test_car_driven_by_keyboard_is_recorded_with_ramped_throttle_reviewed_and_graphed(studio):
    driver = studio("car-2d")
    # hold long enough for one 10 Hz sim step to see the throttle (it starts the take), then
    # let the job that opens the take's file finish before driving on
    driver.play([{"key": "r", "after": 2}, {"hold": "up", "frames": 12, "after": 2}])
    driver.settle()
    assert driver.scene.recording.status is TakeState.RECORDING
    driver.play(
        [
            {"hold": "up", "frames": 45, "after": 2},
            {"hold": "left", "frames": 20},
        ]
    )
    recording = driver.scene.recording
    assert recording.status is TakeState.RECORDING
    driver.play([{"key": "p"}])
    assert recording.status is TakeState.PAUSED
    driver.play([{"key": "p"}, {"key": "return", "after": 10}])
    assert recording.status is TakeState.SAVED
    driver.settle()
    session = read_session(recording.take.path)
    throttle = [raw["throttle"] for raw in session.raw]
    assert session.steps >= 5
    assert 0 < throttle[0] < max(throttle) <= 1  # the keyboard ramps, it does not jump
    assert session.signals["v"][-1] > 0
    driver.play([{"key": "escape"}, {"key": "escape"}])  # the summary, then the scene
    driver.settle()
    _find_in_review_and_graph(driver, session)
    assert len(session.pauses) == 1


def test_a_fake_wheel_records_and_unplugging_pauses_until_it_returns(studio):
    driver = studio("car-2d", input_spec="wheel", backend=FakeBackend(FakeJoystick()))
    driver.play([{"key": "r", "after": 2}, {"device": "added", "after": 2}])
    record = driver.scene
    recording = record.recording
    assert record.source.connection.connected
    axes = record.source.connection.reader.mapping.axes
    throttle = axes["throttle"]
    driver.play([{"axis": throttle.axis, "value": throttle.active_end, "after": 2}], tail_frames=20)
    driver.settle()  # pressing the pedal opened the take's file in a job
    assert recording.status is TakeState.RECORDING
    driver.play([{"device": "removed"}])
    assert recording.status is TakeState.DEVICE_LOST
    assert "unplugged: recording paused" in recording.notice and recording.notice_left > 0
    assert "unplugged" in record.source.warning  # the standing banner, after the notice fades
    recording.notice_left = 0.0
    assert [text for text, _ in record.banners() if text] == [record.source.warning]  # once
    steps = recording.steps
    driver.play([{"device": "added", "after": 5}])
    assert recording.status is TakeState.RECORDING
    driver.play([{"axis": throttle.axis, "value": throttle.active_end}], tail_frames=12)
    assert recording.steps > steps
    confirm = next(
        b
        for b, action in record.source.connection.reader.mapping.buttons.items()
        if action == "confirm"
    )
    driver.play([{"button": confirm}])  # the wheel's own button stops and saves
    assert recording.status is TakeState.SAVED
    driver.settle()
    session = read_session(recording.take.path)
    assert session.input_device.startswith("wheel:")
    assert session.raw[-1]["throttle"] > 0.9
    assert len(session.pauses) == 1
