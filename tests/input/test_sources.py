"""Controllers and every input source on the real envs: keyboard, mouse, bot, script, wheel."""

import json

import numpy as np
import pytest

from peg_studio.errors import ConfigError
from peg_studio.input import open_source
from peg_studio.input.control import ControlState
from peg_studio.input.controllers import CarController, GridController, make_controller
from peg_studio.input.events import (
    AxisMoved,
    CellClicked,
    DeviceAdded,
    DeviceRemoved,
    JoyButtonPressed,
    KeyPressed,
    KeyReleased,
    MouseClicked,
)
from peg_studio.input.fake import FakeJoystick
from peg_studio.tasks import load_task


@pytest.fixture
def grid():
    task = load_task("grid-5x5")
    env = task.make_env(seed=0, slip=0.0)
    observation, info = env.reset(seed=0)
    return task, env, observation, info


@pytest.fixture
def car():
    task = load_task("car-2d")
    env = task.make_env(seed=0)
    observation, info = env.reset(seed=0)
    return task, env, observation, info


def test_grid_controller_clicks_and_directions(grid):
    _, env, _, _ = grid
    controller = make_controller(env)
    assert isinstance(controller, GridController)
    assert env.unwrapped.state_to_cell(env.unwrapped.state) == (0, 0)
    assert controller.action(ControlState(clicked_cell=(0, 1))) == 2  # right
    assert controller.action(ControlState(clicked_cell=(1, 0))) == 1  # down
    assert controller.action(ControlState(clicked_cell=(2, 2))) is None  # not a neighbour
    assert controller.action(ControlState(direction="down")) == 1
    assert controller.action(ControlState()) is None


def test_car_controller_maps_controls_into_the_box(car):
    _, env, _, _ = car
    controller = make_controller(env)
    assert isinstance(controller, CarController)
    action = controller.action(ControlState(steering=-0.5, throttle=0.8, brake=0.3, gear=-1))
    np.testing.assert_allclose(action, [0.5, -0.5, -1.0], rtol=1e-6)
    assert env.action_space.contains(action)


def test_controller_rejects_an_env_it_cannot_drive():
    import gymnasium

    env = gymnasium.make("CartPole-v1")
    with pytest.raises(ConfigError, match="neither action_towards"):
        make_controller(env)


def test_car_controller_validates_at_start_up(car):
    _, env, _, _ = car

    class Broken:
        def __init__(self, env):
            self.inner = env
            self.action_space = env.action_space
            self.unwrapped = self
            self.spec = None

        @staticmethod
        def action_from_controls(steering, throttle, brake, gear):
            return np.array([throttle * 2, steering, gear], dtype=np.float32)

    with pytest.raises(ConfigError, match="outside the action space"):
        CarController(Broken(env))


def test_open_source_rejects_bad_specs(grid, car):
    task, env, _, _ = grid
    with pytest.raises(ConfigError, match='did you mean "keyboard"'):
        open_source("keybaord", task=task, env=env)
    with pytest.raises(ConfigError, match="needs a value"):
        open_source("bot", task=task, env=env)
    with pytest.raises(ConfigError, match="steers a vehicle"):
        open_source("wheel", task=task, env=env)
    with pytest.raises(ConfigError, match="grid task but its env is a car env"):
        open_source("keyboard", task=task, env=car[1])


def test_keyboard_source_grid_arrow_keys_and_clicks(grid):
    task, env, observation, info = grid
    source = open_source("keyboard", task=task, env=env)
    assert source.interactive and source.name == "keyboard"
    source.reset(observation, info)
    frame = source.next_frame(observation, info)
    assert frame.action is None and not frame.has_action  # turn-based: waiting
    source.handle([KeyPressed("right"), KeyReleased("right"), CellClicked((0, 1))])
    frame = source.next_frame(observation, info)
    assert frame.action == 2 and frame.control.direction == "right"
    observation, _, _, _, info = env.step(frame.action)
    frame = source.next_frame(observation, info)  # the queued click on (0, 1): now not a neighbour
    assert frame.control.clicked_cell == (0, 1) and frame.action is None
    # a mouse click in world coordinates: cell (1, 1) is x in [1, 2], y in [1, 2]
    source.handle([MouseClicked((300, 200), 1, world=(1.5, 1.2)), MouseClicked((0, 0), 1, (9, 9))])
    frame = source.next_frame(observation, info)
    assert frame.control.clicked_cell == (1, 1) and frame.action == 1
    assert frame.raw["clicked_cell"] == [1, 1]
    assert source.next_frame(observation, info).action is None  # the click outside was dropped


def test_keyboard_source_car_ramps_over_ticks(car):
    task, env, observation, info = car
    source = open_source("keyboard", task=task, env=env)
    source.handle([KeyPressed("up"), KeyPressed("left")])
    frames = [source.next_frame(observation, info) for _ in range(3)]
    throttles = [f.control.throttle for f in frames]
    assert throttles == pytest.approx([0.15, 0.3, 0.45])  # 1.5 per s at 0.1 s per step
    assert frames[0].control.steering == pytest.approx(-0.25)
    np.testing.assert_allclose(frames[2].action, [0.45, -0.75, 1.0], rtol=1e-6)
    assert frames[0].raw["keys"] == ["left", "up"]


def test_bot_source_plays_the_grid_demonstrator(grid):
    task, env, observation, info = grid
    source = open_source("bot:good", task=task, env=env, seed=3)
    assert source.name == "synthetic:good"
    source.reset(observation, info)
    for _ in range(40):
        frame = source.next_frame(observation, info)
        assert env.action_space.contains(frame.action)
        observation, _, terminated, truncated, info = env.step(frame.action)
        if terminated or truncated:
            break
    assert observation == env.unwrapped.goal_state
    with pytest.raises(ConfigError, match="unknown grid demonstrator"):
        open_source("bot:great", task=task, env=env)


def test_grid_script_source(tmp_path, grid):
    task, env, observation, info = grid
    path = tmp_path / "clicks.json"
    path.write_text(json.dumps([{"click": [0, 1]}, {"move": "down", "buttons": ["record"]}]))
    source = open_source(f"script:{path}", task=task, env=env)
    assert source.name == "script:clicks.json"
    first = source.next_frame(observation, info)
    assert first.action == 2
    observation, _, _, _, info = env.step(first.action)
    second = source.next_frame(observation, info)
    assert second.action == 1 and second.buttons == {"record"}
    assert source.next_frame(observation, info) is None


def test_car_script_source_holds_fields_and_stops(tmp_path, car):
    task, env, observation, info = car
    path = tmp_path / "drive.json"
    path.write_text(
        json.dumps(
            [
                {"t": 0.0, "throttle": 0.6, "buttons": ["record"]},
                {"t": 0.2, "steering": -0.3},
                {"t": 0.35, "brake": 1.0, "throttle": 0.0},
                {"t": 0.5, "stop": True},
            ]
        )
    )
    source = open_source(f"script:{path}", task=task, env=env)
    frames = []
    while (frame := source.next_frame(observation, info)) is not None:
        frames.append(frame)
        observation, *_, info = env.step(frame.action)
    assert len(frames) == 5  # ticks at 0.0, 0.1, 0.2, 0.3, 0.4 s
    assert [f.control.throttle for f in frames] == [0.6, 0.6, 0.6, 0.6, 0.0]
    assert [f.control.steering for f in frames] == [0.0, 0.0, -0.3, -0.3, -0.3]
    assert [bool(f.buttons) for f in frames] == [True, False, False, False, False]
    np.testing.assert_allclose(frames[-1].action, [-1.0, -0.3, 1.0], rtol=1e-6)
    source.reset(observation, info)
    assert source.next_frame(observation, info).control.throttle == 0.6  # replays from the start


@pytest.mark.parametrize(
    ("entries", "message"),
    [
        ([], "non-empty JSON list"),
        ([{"t": 0, "throtle": 1}], 'did you mean "throttle"'),
        ([{"throttle": 1}], "t .seconds of sim time"),
        ([{"t": 1}, {"t": 0.5}], "must not decrease"),
        ([{"t": 0, "stop": True}, {"t": 1}], "only the last entry"),
        ([{"t": 0, "buttons": ["recrod"]}], "unknown button"),
        ([{"t": 0, "gear": 2}], "gear must be 1 or -1"),
    ],
)
def test_car_script_errors(tmp_path, car, entries, message):
    task, env, _, _ = car
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(entries))
    with pytest.raises(ConfigError, match=message):
        open_source(f"script:{path}", task=task, env=env)


def test_grid_script_errors(tmp_path, grid):
    task, env, _, _ = grid
    path = tmp_path / "bad.json"
    path.write_text(json.dumps([{"move": "rigth"}]))
    with pytest.raises(ConfigError, match=r'entry 0: unknown move .*did you mean "right"'):
        open_source(f"script:{path}", task=task, env=env)
    path.write_text(json.dumps([{"click": [0, 1], "move": "down"}]))
    with pytest.raises(ConfigError, match='entry 0: give exactly one of "click"'):
        open_source(f"script:{path}", task=task, env=env)
    path.write_text("[{")
    with pytest.raises(ConfigError, match="not a JSON script"):
        open_source(f"script:{path}", task=task, env=env)
    with pytest.raises(ConfigError, match="not found"):
        open_source(f"script:{tmp_path / 'none.json'}", task=task, env=env)


def test_wheel_source_hotplug_pause_resume_and_calibration(car, tmp_path):
    task, env, observation, info = car
    source = open_source("wheel", task=task, env=env, config_dir=tmp_path)
    assert source.next_frame(observation, info).action is None
    assert "No wheel" in source.warning
    wheel = FakeJoystick(instance_id=4)
    notices = source.handle([DeviceAdded(0, wheel), AxisMoved(4, 0, 0.5), AxisMoved(4, 2, -1.0)])
    assert [n.kind for n in notices] == ["connected"]
    assert source.name.startswith("wheel:Logitech G29") and source.warning == ""
    frame = source.next_frame(observation, info)
    assert frame.control.throttle == 1.0 and frame.control.brake == 0.0  # brake never moved
    assert frame.control.steering == pytest.approx((0.5 - 0.01) / 0.99)
    assert frame.raw["axes"] == {"0": 0.5, "2": -1.0}
    source.handle([KeyPressed("f5"), JoyButtonPressed(4, 8)])  # keyboard record, wheel pause
    assert source.next_frame(observation, info).buttons == {"record", "pause"}
    (removed,) = source.handle([DeviceRemoved(4)])
    assert removed.pause and "paused" in source.warning
    assert source.next_frame(observation, info).action is None
    (back,) = source.handle([DeviceAdded(0, FakeJoystick(instance_id=5))])
    assert back.kind == "reconnected" and back.resume and source.warning == ""
    assert source.next_frame(observation, info).control.throttle == 0.0  # first-motion rule
    # calibrate: this pedal set has throttle on axis 1, brake on axis 3, not inverted
    calibration = source.start_calibration()
    assert source.next_frame(observation, info).action is None  # no driving while calibrating
    source.handle([AxisMoved(5, 0, 0.0)])
    calibration.confirm()
    source.handle([AxisMoved(5, 0, -0.95)])
    calibration.confirm()
    source.handle([AxisMoved(5, 0, 0.95)])
    calibration.confirm()
    source.handle([AxisMoved(5, 1, -1.0), AxisMoved(5, 1, 1.0), AxisMoved(5, 1, -1.0)])
    calibration.confirm()
    source.handle([AxisMoved(5, 3, -1.0), AxisMoved(5, 3, 1.0), AxisMoved(5, 3, -1.0)])
    assert calibration.confirm() and calibration.done
    mapping = source.finish_calibration()
    assert mapping.axes["throttle"].axis == 1 and not mapping.axes["throttle"].inverted
    assert (tmp_path / "devices" / f"{wheel.guid}.json").exists()
    source.handle([AxisMoved(5, 1, 1.0)])
    assert source.next_frame(observation, info).control.throttle == 1.0
    # a new source for the same wheel picks up the saved calibration
    again = open_source("wheel", task=task, env=env, config_dir=tmp_path)
    again.handle([DeviceAdded(0, FakeJoystick(instance_id=6)), AxisMoved(6, 1, 1.0)])
    assert again.connection.reader.mapping == mapping
    assert again.next_frame(observation, info).control.throttle == 1.0


def test_bot_source_drives_the_car_to_the_goal(car):
    task, env, observation, info = car
    source = open_source("bot:good", task=task, env=env, seed=0)
    source.reset(observation, info)
    for _ in range(600):
        frame = source.next_frame(observation, info)
        assert env.action_space.contains(frame.action)
        np.testing.assert_allclose(
            frame.action,
            env.unwrapped.action_from_controls(
                frame.raw["steering"], frame.raw["throttle"], frame.raw["brake"], frame.raw["gear"]
            ),
        )
        observation, _, terminated, truncated, info = env.step(frame.action)
        if terminated or truncated:
            break
    assert terminated and info["event"] == "goal"
