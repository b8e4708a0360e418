"""The headless script format: parsing, validation messages, event timing."""

import pygame
import pytest

from peg_studio.errors import ConfigError
from peg_studio.ui.headless import ScriptPlayer, load_script


def test_steps_are_timed_relative_or_absolute():
    steps = load_script(
        [
            {"key": "space", "after": 3},
            {"hold": "up", "frames": 5},
            {"click": "home.record", "at": 20},
        ]
    )
    assert [(step.frame, step.action) for step in steps] == [(3, "key"), (4, "hold"), (20, "click")]


@pytest.mark.parametrize(
    ("script", "expected"),
    [
        ([{"press": "space"}], "unknown key"),
        ([{"key": "space", "click": "x"}], "exactly one action"),
        ([{"key": "spacebar"}], "unknown key name 'spacebar'"),
        ({"nope": []}, "a script is a JSON list"),
    ],
)
def test_bad_scripts_are_clear_config_errors(script, expected):
    with pytest.raises(ConfigError, match=expected):
        load_script(script)


def test_missing_script_file_names_it(tmp_path):
    with pytest.raises(ConfigError, match=r"cannot read script file .*none\.json: not found"):
        load_script(tmp_path / "none.json")


def test_player_posts_key_down_then_up_after_the_hold():
    pygame.display.init()
    pygame.display.set_mode((64, 64))
    pygame.event.clear()
    player = ScriptPlayer(load_script([{"hold": "left", "frames": 3, "after": 0}]))
    seen = []
    for frame in range(5):
        player(None)
        seen += [
            (frame, event.type)
            for event in pygame.event.get()
            if event.type in (pygame.KEYDOWN, pygame.KEYUP)
        ]
    assert seen == [(0, pygame.KEYDOWN), (3, pygame.KEYUP)]
    assert player.finished


class _JobsBusyUntil:
    """A job runner whose one job ends at a given frame of the player."""

    def __init__(self, player, last_busy_frame):
        self.player, self.last_busy_frame = player, last_busy_frame

    def poll(self):
        pass

    @property
    def busy(self):
        return self.player.frame <= self.last_busy_frame


def test_a_wait_gives_the_scene_idle_frames_after_the_last_job_ends():
    pygame.display.init()
    pygame.display.set_mode((64, 64))
    pygame.event.clear()
    player = ScriptPlayer(load_script([{"wait": "jobs"}, {"key": "s"}]))
    app = type("App", (), {})()
    app.context = type("Context", (), {})()
    app.context.jobs = _JobsBusyUntil(player, last_busy_frame=10)  # ends long after the wait began
    pressed_at = None
    for frame in range(40):
        player(app)
        if any(event.type == pygame.KEYDOWN for event in pygame.event.get()):
            pressed_at = frame
            break
    # The scene sees the finished job in its next frame update; the key waits for that and more.
    assert pressed_at is not None and pressed_at >= 10 + 3
