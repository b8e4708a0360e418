"""The operator field from the person's side: it starts empty, Enter confirms it, it is required."""

import numpy as np
import pygame

from peg_studio.session import read_session
from peg_studio.ui import theme
from peg_studio.ui.dialogs import FailureDialog
from peg_studio.ui.home import HomeScene
from peg_studio.ui.record import RecordScene


def _red_pixels_under_the_field(driver, home):
    """How many pixels of the warning colour the line under the operator field shows."""
    driver.app.draw(0.0)
    field = home.named["home.operator"].get_abs_rect()
    line = pygame.Rect(field.x, field.bottom, field.width, 24)
    pixels = pygame.surfarray.array3d(driver.app.window.subsurface(line))
    return int(np.all(np.abs(pixels.astype(int) - theme.BAD) <= 40, axis=-1).sum())


def test_the_operator_field_starts_empty_whoever_is_logged_in(studio):
    driver = studio("grid-5x5", operator="")
    home = driver.scene
    assert home.named["home.operator"].get_text() == ""
    assert driver.app.context.operator == ""


def test_recording_needs_an_operator_and_says_so_under_the_field(studio, tmp_path):
    driver = studio("grid-5x5", operator="")
    driver.settle()
    home = driver.scene
    assert _red_pixels_under_the_field(driver, home) == 0
    driver.play([{"key": "r"}], tail_frames=3)
    assert driver.scene is home  # Record did not open with nobody's name
    assert home.operator_needed and _red_pixels_under_the_field(driver, home) > 20
    assert home.named["home.operator"].is_focused  # the cursor waits in the field
    driver.play([{"text": "   "}, {"key": "return"}, {"click": "home.record", "after": 2}])
    assert driver.scene is home  # spaces are no name either

    driver.play([{"click": "home.operator"}, {"text": "李娜 😀"}, {"key": "return"}])
    assert driver.scene is home and not isinstance(driver.scene, FailureDialog)
    assert driver.app.context.operator == "李娜 😀"
    assert not home.operator_needed and _red_pixels_under_the_field(driver, home) == 0
    assert not home.named["home.operator"].is_focused  # Enter confirmed the field
    driver.play([{"key": "r", "after": 2}])  # so the shortcut works again
    record = driver.scene
    assert isinstance(record, RecordScene)
    driver.play([{"key": "f5"}])
    driver.settle()
    driver.play([{"key": "return", "after": 2}])
    driver.settle()
    assert read_session(record.recording.take.path).operator == "李娜 😀"


def test_enter_in_the_operator_field_confirms_it(studio):
    driver = studio("grid-5x5")
    driver.settle()
    driver.play([{"click": "home.operator"}, {"text": " Ada"}, {"key": "return"}], tail_frames=3)
    assert isinstance(driver.scene, HomeScene)  # no "unknown screen 'operator'"
    assert driver.app.context.operator == "tester Ada"


def test_a_bot_records_without_an_operator_name(studio):
    driver = studio("grid-5x5", operator="", input_spec="bot:good")
    driver.play([{"key": "r", "after": 2}])
    assert isinstance(driver.scene, RecordScene)
    assert driver.scene.recording.operator.startswith("synthetic")


def test_the_r_that_asked_for_a_name_is_not_typed_into_it(studio):
    """SDL sends a key's text right after it: R (record) must not become the name "r"."""
    driver = studio("grid-5x5", operator="")
    driver.settle()
    home = driver.scene
    for event in (
        pygame.event.Event(pygame.KEYDOWN, key=pygame.K_r, mod=0, unicode="r", scancode=21),
        pygame.event.Event(pygame.TEXTINPUT, text="r"),
    ):
        pygame.event.post(event)
    driver.play([], tail_frames=3)
    assert home.named["home.operator"].is_focused and home.operator_needed
    assert home.named["home.operator"].get_text() == "" and driver.app.context.operator == ""
    driver.play([{"text": "rosa"}], tail_frames=3)  # typed next: an r is an r again
    assert driver.app.context.operator == "rosa"
