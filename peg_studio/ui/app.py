"""The studio's main loop: fixed-timestep simulation, drawing at the display's rate.

Each frame the loop reads events, advances the top scene by as many fixed
steps of `scene.step_dt` as the elapsed time allows (an accumulator, so a slow
frame is caught up on the next frames and never slows the simulation), then
draws every visible scene with `alpha`, the fraction of a step not yet
simulated, for interpolation. Wall-clock time only decides *how many* steps
run, never their length. Headless runs use a fixed frame time instead of the
clock, so a scripted run is exactly reproducible.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pygame

from peg_studio.ui import theme
from peg_studio.ui.failures import describe_failure
from peg_studio.ui.jobs import JobRunner
from peg_studio.ui.scenes import Push, Quit, Scene, SceneStack, Transition

_log = logging.getLogger(__name__)

DEFAULT_WINDOW = (1280, 800)
MIN_WINDOW = (960, 640)
MAX_BACKLOG_S = 1.0
"""Simulation time not yet run that the loop keeps; a longer stall (a dragged window) is skipped."""
MAX_STEPS_PER_FRAME = 240
"""Steps run in one frame at most; the rest of the backlog is run on the following frames."""
STEP_EPSILON_S = 1e-9
"""Rounding slack, so that 20 steps of 0.05 s fit in exactly one second."""


@dataclass
class StudioContext:
    """What every scene shares: the chosen task, folders, input device, jobs and the window."""

    task_name: str
    sessions_dir: Path
    input_spec: str = "keyboard"
    can_replay: Path | None = None
    """A CAN log Record plays into a can:FILE input (`studio --replay LOG`)."""
    operator: str = ""
    seed: int = 0
    headless: bool = False
    jobs: JobRunner = field(default_factory=JobRunner)
    window_size: tuple[int, int] = DEFAULT_WINDOW
    log_path: Path | None = None
    frame_index: int = 0
    extra_session_dirs: tuple[Path, ...] = ()
    app: Any = None
    """The running `App` (scenes use it only for `app.joysticks` and the pointer position)."""


class App:
    """One window, one scene stack, one loop."""

    def __init__(
        self,
        context: StudioContext,
        first_scene: Scene,
        *,
        headless: bool = False,
        fps: int = 60,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        pygame.display.init()
        pygame.font.init()
        pygame.joystick.init()
        pygame.display.set_caption("PeG Studio")
        flags = 0 if headless else pygame.RESIZABLE
        self.window = pygame.display.set_mode(context.window_size, flags)
        self.context = context
        context.app = self
        context.headless = headless
        self.fps = fps
        self.headless = headless
        self._clock = clock
        self._ticker = pygame.time.Clock()
        self.stack = SceneStack(context)
        self.backlog_s = 0.0
        self.frame_before: list[Callable[[App], None]] = []
        self.sim_steps = 0
        self._guard("opening the studio", lambda: Push(first_scene))

    # --- running ----------------------------------------------------------------------------

    def run(self, max_frames: int | None = None) -> int:
        """Run until the last scene is left (or `max_frames` frames); return an exit status.

        The window stays open afterwards (for a screenshot); call `close`.
        """
        last = self._clock()
        frames = 0
        while len(self.stack) and (max_frames is None or frames < max_frames):
            if self.headless:
                elapsed = 1.0 / self.fps
            else:
                now = self._clock()
                elapsed, last = now - last, now
            self.frame(elapsed)
            frames += 1
            if not self.headless:
                self._ticker.tick(self.frame_rate)
        return 0

    @property
    def frame_rate(self) -> int:
        """Frames a second the loop waits for: the top scene's rate, at most the app's."""
        scene = self.stack.top
        return min(self.fps, scene.frame_rate) if scene is not None else self.fps

    def frame(self, elapsed: float) -> None:
        """One displayed frame: events, fixed simulation steps, drawing."""
        for hook in self.frame_before:
            hook(self)
        self.context.jobs.poll()
        for event in pygame.event.get():
            self._dispatch(event)
            if not len(self.stack):
                return
        scene = self.stack.top
        if scene is None:
            return
        self._guard("updating the screen", lambda: scene.frame_update(elapsed))
        self.backlog_s = min(self.backlog_s + max(elapsed, 0.0), MAX_BACKLOG_S)
        steps = 0
        while self.backlog_s >= scene.step_dt - STEP_EPSILON_S and steps < MAX_STEPS_PER_FRAME:
            self.backlog_s -= scene.step_dt
            steps += 1
            self.sim_steps += 1
            if self._guard("updating the simulation", lambda: scene.update(scene.step_dt)):
                return
            if self.stack.top is not scene:
                self.backlog_s = 0.0
                break
        alpha = min(max(self.backlog_s / scene.step_dt, 0.0), 1.0)
        self.draw(alpha if scene is self.stack.top else 0.0)
        self.context.frame_index += 1

    def draw(self, alpha: float) -> None:
        """Draw the visible scenes bottom first and show the frame."""
        self.window.fill(theme.BACKGROUND)
        scenes = self.stack.visible()
        for scene in scenes:
            scene_alpha = alpha if scene is self.stack.top else 0.0
            if self._guard(
                "drawing the screen", lambda s=scene, a=scene_alpha: s.draw(self.window, a)
            ):
                return
        pygame.display.flip()

    def _dispatch(self, event: pygame.event.Event) -> None:
        if event.type == pygame.QUIT:
            self._guard("closing the studio", self.stack.close)
            return
        if event.type == pygame.VIDEORESIZE and not self.headless:
            self.resize(event.size)
        scene = self.stack.top
        if scene is not None:
            self._guard("handling input", lambda: scene.handle_event(event))

    def resize(self, size: tuple[int, int]) -> None:
        """Lay every scene out for a new window size (at least MIN_WINDOW)."""
        size = (max(size[0], MIN_WINDOW[0]), max(size[1], MIN_WINDOW[1]))
        if pygame.display.get_surface().get_size() != size:
            self.window = pygame.display.set_mode(size, pygame.RESIZABLE)
        self.context.window_size = size
        for scene in self.stack:
            self._guard("laying out the screen", lambda s=scene: s.resize(size))

    def _guard(self, doing: str, call: Callable[[], Transition | None]) -> bool:
        """Run a scene call; apply the transition it returns; turn any failure into a dialog.

        Returns True when the call failed (the caller stops the frame there).
        """
        try:
            self.stack.apply(call())
            return False
        except Exception as error:  # no traceback reaches the user: it goes to the log
            self.show_failure(describe_failure(error, doing), opaque=doing.startswith("drawing"))
            return True

    def show_failure(self, failure, *, opaque: bool = False) -> None:
        """Put a dialog with `failure` on top; a failing dialog ends the app (logged)."""
        from peg_studio.ui.dialogs import FailureDialog

        top = self.stack.top
        if isinstance(top, FailureDialog):
            _log.error("a failure dialog failed; closing the studio")
            self.stack.apply(Quit())
            return
        try:
            self.stack.apply(Push(FailureDialog(failure, opaque=opaque)))
        except Exception:
            _log.exception("could not show a failure dialog; closing the studio")
            self.stack.apply(Quit())

    def screenshot(self, path: Path) -> Path:
        """Save the current frame as PNG."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        pygame.image.save(self.window, str(path))
        return path

    def close(self) -> None:
        """Leave every scene, stop jobs, close the window."""
        try:
            self.stack.apply(Quit())
        finally:
            self.context.jobs.shutdown()
            pygame.display.quit()
