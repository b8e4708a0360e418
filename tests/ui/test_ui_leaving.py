"""Leaving from the person's side: Esc, the window's close button, and the save question."""

import threading

import pygame
import pytest

from peg_studio.session import read_session
from peg_studio.session.take import TakeState
from peg_studio.ui.dialogs import QuestionDialog
from peg_studio.ui.home import HomeScene
from peg_studio.ui.record import RecordScene


def _close_window(driver):
    """What the window manager sends when the person clicks the window's close button."""
    pygame.event.post(pygame.event.Event(pygame.QUIT))
    driver.play([], tail_frames=4)


def _start_a_take(driver):
    """Open Record on the grid and take one step by clicking a free neighbour cell."""
    driver.play([{"key": "r", "after": 2}])
    record = driver.scene
    assert isinstance(record, RecordScene)
    unwrapped = record.env.unwrapped
    row, col = unwrapped.state_to_cell(unwrapped.state)
    for cell in ((row + 1, col), (row, col + 1), (row - 1, col), (row, col - 1)):
        inside = 0 <= cell[0] < unwrapped.nrow and 0 <= cell[1] < unwrapped.ncol
        if inside and unwrapped.cell_to_state(*cell) not in unwrapped.obstacle_states:
            break
    driver.play([{"cell": list(cell)}])
    driver.settle()  # the first click opens the take's file in a job
    assert record.recording.status is TakeState.RECORDING and record.recording.steps >= 1
    return record


def _footer_and_buttons(dialog):
    """(key, label) pairs as the footer shows them and as the buttons are labelled."""
    footer = [tuple(hint) for hint in dialog.hints]
    buttons = []
    for choice in dialog.choices:
        text = dialog.named[f"question.{choice.answer}"].text
        label, key = text.rsplit("[", 1)
        buttons.append((key.rstrip("]"), label.strip()))
    return footer, buttons


def test_the_save_question_offers_cancel_and_esc_cancels(studio):
    driver = studio("grid-5x5")
    driver.settle()
    record = _start_a_take(driver)
    driver.play([{"key": "escape"}])
    dialog = driver.scene
    assert isinstance(dialog, QuestionDialog)
    footer, buttons = _footer_and_buttons(dialog)
    assert footer == buttons == [("Enter", "Save"), ("D", "Discard"), ("Esc", "Cancel")]
    assert record.recording.status is TakeState.PAUSED  # nothing recorded while asked

    driver.play([{"key": "escape"}])  # Esc is Cancel: back to the take, nothing saved
    assert driver.scene is record
    assert record.recording.status is TakeState.PAUSED and record.recording.take is not None
    steps = record.recording.steps

    driver.play([{"key": "escape"}, {"click": "question.discard", "after": 2}])
    driver.settle()
    assert isinstance(driver.scene, HomeScene)
    session = read_session(record.recording.take.path)
    assert session.outcome == "discarded" and session.steps == steps


def test_closing_the_window_mid_take_asks_and_saves_on_save(studio):
    driver = studio("grid-5x5")
    driver.settle()
    record = _start_a_take(driver)
    _close_window(driver)
    assert isinstance(driver.scene, QuestionDialog)  # asked, not quit
    _close_window(driver)  # closing again while asked waits for the answer
    assert isinstance(driver.scene, QuestionDialog)
    driver.play([{"key": "escape"}])
    assert driver.scene is record and record.recording.active  # Cancel: still there

    _close_window(driver)
    driver.play([{"key": "return"}])  # Save
    assert len(driver.app.stack) == 0  # the studio has quit
    session = read_session(record.recording.take.path)
    assert session.outcome != "discarded" and session.steps == record.recording.steps


def test_leaving_record_without_a_take_asks_nothing(studio):
    driver = studio("grid-5x5")
    driver.settle()
    driver.play([{"key": "r", "after": 2}, {"key": "escape", "after": 4}])
    assert isinstance(driver.scene, HomeScene)
    driver.play([{"key": "r", "after": 2}])
    assert isinstance(driver.scene, RecordScene)
    _close_window(driver)
    assert len(driver.app.stack) == 0


def test_esc_closes_an_open_drop_down_before_it_quits(studio):
    driver = studio("grid-5x5")
    driver.settle()
    home = driver.scene
    driver.play([{"click": "home.task", "after": 2}], tail_frames=4)
    assert any(".option." in name for name in home.widgets())  # the list is open
    driver.play([{"key": "escape"}], tail_frames=4)
    assert driver.scene is home  # Esc closed the list, the studio is still there
    assert not any(".option." in name for name in home.widgets())
    assert driver.app.context.task_name == "grid-5x5"  # and chose nothing
    driver.play([{"key": "escape"}])
    assert len(driver.app.stack) == 0  # nothing would be lost: Esc on Home quits


@pytest.fixture
def running_job(studio):
    """A studio whose job runner has a long job (training, say) running until cancelled."""
    driver = studio("grid-5x5")
    driver.settle()
    stopped = threading.Event()

    def work(progress):
        while progress(0, 1, "training"):
            stopped.wait(0.01)

    job = driver.app.context.jobs.start_thread("train", "training grid-5x5", work)
    yield driver, job
    job.cancel()


@pytest.mark.parametrize("how", ["escape", "close"])
def test_quitting_home_asks_while_a_job_would_be_lost(running_job, how):
    driver, job = running_job
    home = driver.scene
    leave = (
        (lambda: driver.play([{"key": "escape"}]))
        if how == "escape"
        else lambda: _close_window(driver)
    )
    leave()
    dialog = driver.scene
    assert isinstance(dialog, QuestionDialog)
    assert "training grid-5x5" in dialog.question
    footer, buttons = _footer_and_buttons(dialog)
    assert footer == buttons == [("Enter", "Quit"), ("Esc", "Cancel")]
    driver.play([{"key": "escape"}])
    assert driver.scene is home and job.running  # Cancel keeps the studio and the job
    leave()
    driver.play([{"click": "question.quit", "after": 2}], tail_frames=4)
    assert len(driver.app.stack) == 0
