"""A studio driven headless by scripts, for the end-to-end and screenshot tests."""

import time

import pytest

from peg_studio.ui.app import App, StudioContext
from peg_studio.ui.headless import ScriptPlayer, load_script
from peg_studio.ui.home import HomeScene

MAX_SCRIPT_FRAMES = 3000


def _train_grid_policy(sessions_dir):
    from peg_studio.paths import EXAMPLES_DIR
    from peg_studio.session import iter_session_paths
    from peg_studio.ui.training import new_run_folder, train_job
    from peg_studio.worlds.training import TrainRequest

    paths = [str(p) for p in iter_session_paths([EXAMPLES_DIR]) if p.name.startswith("grid-5x5-")]
    folder = new_run_folder(sessions_dir, "grid-5x5")
    train_job("grid-5x5", paths, TrainRequest(), str(folder))
    return folder


@pytest.fixture
def train_grid_policy():
    """`train_grid_policy(sessions_dir)`: a real grid-5x5 training run where the Replay scene
    finds it, trained on the bundled examples; returns the run's folder."""
    return _train_grid_policy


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

    def wait_while(self, busy, timeout_s=600, *, settle=True):
        """Frames until `busy()` is false: a worker process trains or rolls out in real time;
        then, with `settle`, until every job has ended (not for Replay's first episode: its
        job goes on to the last one)."""
        started = time.monotonic()
        while busy():
            assert time.monotonic() - started < timeout_s, "the studio's job did not finish"
            time.sleep(0.2)
            self.play([], tail_frames=2)
        if settle:
            self.settle()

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
