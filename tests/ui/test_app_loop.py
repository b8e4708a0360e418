"""The fixed-timestep loop: step counts follow elapsed time, a slow frame is caught up."""

import pygame
import pytest

from peg_studio.ui.app import MAX_BACKLOG_S, App, StudioContext
from peg_studio.ui.dialogs import FailureDialog
from peg_studio.ui.scenes import Pop, Scene


class Stepper(Scene):
    name = "stepper"
    step_dt = 0.05

    def __init__(self):
        self.sim_time = 0.0
        self.alphas = []
        self.fail_on_step = None
        self.steps = 0

    def update(self, dt):
        self.steps += 1
        if self.steps == self.fail_on_step:
            raise ZeroDivisionError("boom")
        self.sim_time += dt

    def draw(self, surface, alpha):
        self.alphas.append(alpha)


@pytest.fixture
def app(tmp_path):
    scene = Stepper()
    app = App(StudioContext(task_name="grid-5x5", sessions_dir=tmp_path), scene, headless=True)
    yield app, scene
    app.close()


def test_steps_follow_elapsed_time_and_alpha_is_the_remainder(app):
    app, scene = app
    for _ in range(10):
        app.frame(1 / 60)
    assert scene.steps == 3  # 10/60 s = 0.1667 s -> 3 steps of 0.05 s
    assert scene.alphas[-1] == pytest.approx((10 / 60 - 0.15) / 0.05)


def test_a_slow_frame_is_caught_up_not_lost(app):
    app, scene = app
    app.frame(0.5)  # a frame that took half a second
    assert scene.sim_time == pytest.approx(0.5)
    for _ in range(30):
        app.frame(1 / 60)
    assert scene.sim_time == pytest.approx(1.0, abs=0.05)


def test_a_stall_longer_than_the_backlog_limit_is_dropped(app):
    app, scene = app
    app.frame(5.0)
    assert scene.sim_time == pytest.approx(MAX_BACKLOG_S)


def test_a_failing_scene_shows_a_dialog_instead_of_raising(app, tmp_path):
    app, scene = app
    scene.fail_on_step = 1
    app.frame(0.06)
    dialog = app.stack.top
    assert isinstance(dialog, FailureDialog)
    assert "ZeroDivisionError: boom" in dialog.failure.what
    app.stack.apply(Pop())
    assert app.stack.top is scene


def test_window_close_leaves_every_scene(app):
    app, _scene = app
    pygame.event.post(pygame.event.Event(pygame.QUIT))
    app.frame(1 / 60)
    assert len(app.stack) == 0
