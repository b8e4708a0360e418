"""A studio driven headless by scripts, for the end-to-end and screenshot tests."""

import pytest

from peg_studio.ui.app import App, StudioContext
from peg_studio.ui.headless import ScriptPlayer, load_script
from peg_studio.ui.home import HomeScene

MAX_SCRIPT_FRAMES = 3000


class StudioDriver:
    """The real application on the dummy video driver; `play` runs a script to its end."""

    def __init__(
        self,
        tmp_path,
        task,
        *,
        input_spec="keyboard",
        backend=None,
        size=(1280, 800),
        operator="tester",
    ):
        context = StudioContext(
            task_name=task,
            sessions_dir=tmp_path / "sessions",
            input_spec=input_spec,
            operator=operator,
            window_size=size,
        )
        context.joystick_backend = backend
        self.app = App(context, HomeScene(), headless=True)

    @property
    def scene(self):
        return self.app.stack.top

    def play(self, steps, tail_frames=8):
        player = ScriptPlayer(load_script(steps))
        self.app.frame_before.append(player)
        try:
            for _ in range(MAX_SCRIPT_FRAMES):
                if player.finished:
                    break
                self.app.frame(1 / 60)
            else:
                raise AssertionError("the script did not finish")
            for _ in range(tail_frames):
                self.app.frame(1 / 60)
        finally:
            self.app.frame_before.remove(player)

    def settle(self):
        """Let background jobs finish and their results reach the scene."""
        self.play([{"wait": "jobs"}], tail_frames=3)

    def close(self):
        self.app.close()


@pytest.fixture
def studio(tmp_path, monkeypatch):
    monkeypatch.setenv("PEG_STUDIO_LOGS", str(tmp_path / "logs"))
    drivers = []

    def open_studio(task, **options):
        driver = StudioDriver(tmp_path, task, **options)
        drivers.append(driver)
        return driver

    yield open_studio
    for driver in drivers:
        driver.close()
