"""Control model, key maps and keyboard driving (pure: no pygame except the name check)."""

import itertools

import pytest

from peg_studio.errors import ConfigError
from peg_studio.input.control import NEUTRAL, ControlState
from peg_studio.input.events import KeyPressed, KeyReleased
from peg_studio.input.keyboard import KeyboardControls, approach
from peg_studio.input.keymap import KEY_NAMES, load_keymap, parse_keymap


def test_control_state_clips_and_validates():
    state = ControlState(steering=3, throttle=-1, brake=2, buttons={"record"})
    assert (state.steering, state.throttle, state.brake) == (1.0, 0.0, 1.0)
    assert state.to_raw() == {
        "steering": 1.0,
        "throttle": 0.0,
        "brake": 1.0,
        "gear": 1,
        "buttons": ["record"],
    }
    with pytest.raises(ConfigError, match="gear"):
        ControlState(gear=0)
    with pytest.raises(ConfigError, match="record"):
        ControlState(buttons={"recrod"})
    assert NEUTRAL.to_raw()["throttle"] == 0.0


def test_every_key_name_is_a_pygame_name():
    import pygame

    pygame.init()
    for name in KEY_NAMES:
        assert pygame.key.name(pygame.key.key_code(name)) == name, name


def test_default_keymap_loads():
    keymap = load_keymap()
    assert "left" in keymap.keys_for("steer_left")
    assert set(keymap.actions_for("left")) == {"steer_left", "move_left"}


def test_unknown_key_name_suggests_nearest():
    with pytest.raises(ConfigError, match=r'did you mean "space"'):
        parse_keymap({"keys": {"brake": ["spcae"]}})
    with pytest.raises(ConfigError, match=r'did you mean "left shift"'):
        parse_keymap({"keys": {"brake": ["left shfit"]}})
    with pytest.raises(ConfigError, match=r'unknown action .*did you mean "throttle"'):
        parse_keymap({"keys": {"throttel": ["w"]}})
    with pytest.raises(ConfigError, match="unknown key 'rampp'"):
        parse_keymap({"rampp": {}})


def test_keymap_file_errors_name_the_file(tmp_path):
    path = tmp_path / "keys.toml"
    path.write_text('kind = "keymap"\n[keys]\nthrottle = ["upp"]\n')
    with pytest.raises(ConfigError, match=r'keys.toml: unknown key name .upp.*"up"'):
        load_keymap(path)
    path.write_text("[keys\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_keymap(path)


def test_approach_is_rate_limited_and_lands_exactly():
    assert approach(0.0, 1.0, 2.0, 4.0, 0.1) == pytest.approx(0.2)
    assert approach(0.5, 0.0, 2.0, 4.0, 0.1) == pytest.approx(0.1)
    assert approach(0.05, 0.0, 2.0, 4.0, 0.1) == 0.0
    assert approach(0.9, 1.0, 2.0, 4.0, 0.1) == 1.0
    # crossing zero from the other side first returns at the faster rate
    assert approach(-0.5, 1.0, 2.0, 4.0, 0.1) == pytest.approx(-0.1)


def test_keyboard_ramps_steering_and_throttle():
    keyboard = KeyboardControls(load_keymap())
    keyboard.handle(KeyPressed("up"))
    keyboard.handle(KeyPressed("right"))
    dt = 0.1
    states = [keyboard.tick(dt) for _ in range(10)]
    throttles = [s.throttle for s in states]
    assert throttles[0] == pytest.approx(0.15)  # 1.5 per second, not a jump to 1
    assert all(b > a for a, b in itertools.pairwise(throttles[:7]))
    assert throttles[-1] == 1.0
    assert states[0].steering == pytest.approx(0.25)
    assert states[-1].steering == 1.0
    keyboard.handle(KeyReleased("right"))
    assert keyboard.tick(dt).steering == pytest.approx(0.6)  # returns at 4 per second


def test_presses_reach_exactly_one_tick():
    keyboard = KeyboardControls(load_keymap())
    keyboard.handle(KeyPressed("f5"))
    keyboard.handle(KeyReleased("f5"))  # pressed and released between two ticks
    keyboard.handle(KeyPressed("right"))
    keyboard.handle(KeyPressed("right"))  # key repeat is not a second press
    keyboard.handle(KeyReleased("right"))
    keyboard.handle(KeyPressed("down"))
    first, second, third = (keyboard.tick(0.05) for _ in range(3))
    assert first.buttons == {"record"} and first.direction == "right"
    assert second.buttons == frozenset() and second.direction == "down"
    assert third.direction is None


def test_gear_toggle():
    keyboard = KeyboardControls(load_keymap())
    keyboard.handle(KeyPressed("g"))
    assert keyboard.tick(0.1).gear == -1
    keyboard.handle(KeyReleased("g"))
    assert keyboard.tick(0.1).gear == -1
    keyboard.handle(KeyPressed("g"))
    assert keyboard.tick(0.1).gear == 1
