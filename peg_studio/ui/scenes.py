"""The scene stack: screens with an explicit lifecycle, transitions returned as data.

A scene never switches screens itself: `handle_event` and `update` return a
`Transition` (`Push`, `Pop`, `Replace`, `Quit`) or None, and the `SceneStack`
applies it, calling `enter`, `pause`, `resume` and `exit` in a fixed order.
So whole navigation flows are tested with plain objects, without a window.
`draw` only reads state; it must never change it.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any


class Scene:
    """Base of every screen. Override what you need; every hook has a no-op default.

    `step_dt` is the fixed simulation step (seconds) the app loop calls `update`
    with: a recording scene sets it to its env's physics step, other scenes keep
    the UI rate. `opaque = False` makes the stack draw the scene below first (dialogs).
    """

    name = "scene"
    step_dt = 1 / 60
    still = False
    """Nothing on the screen moves by itself (menus, tables, plots): see `frame_rate`."""
    opaque = True
    waits_for_answer = False
    """A question is on screen: closing the window waits for its answer."""

    @property
    def frame_rate(self) -> int:
        """How many frames a second the window is redrawn at while this scene is on top (at
        most the app's): 60, and 30 for a `still` screen. Each redraw and flip of the
        window takes CPU that the studio's jobs and a training worker could use: at 60 the
        studio idle at Home took 95 % of a core."""
        return 30 if self.still else 60

    def enter(self, context: Any) -> None:
        """Called once when pushed; `context` is the app's shared `StudioContext`."""
        self.context = context

    def exit(self) -> None:
        """Called once when popped or replaced: release files, devices and jobs."""

    def pause(self) -> None:
        """Another scene was pushed on top: stop clocks and recording."""

    def resume(self, result: object = None) -> None:
        """The scene on top was popped; `result` is what it returned with `Pop`."""

    def handle_event(self, event: Any) -> Transition | None:
        """One input event (already routed through the UI manager)."""
        return None

    def update(self, dt: float) -> Transition | None:
        """Advance by one fixed step of `dt` seconds."""
        return None

    def frame_update(self, elapsed: float) -> Transition | None:
        """Once per displayed frame with the frame's duration: widget animations, job polling."""
        return None

    def draw(self, surface: Any, alpha: float) -> None:
        """Draw the current state; `alpha` in [0, 1) interpolates between the last two steps."""

    def resize(self, size: tuple[int, int]) -> None:
        """The window changed size: lay out again."""

    def close_requested(self) -> Transition | None:
        """The person closes the window while this scene is on top: may it be left?

        None when nothing here would be lost (it is left, and the scene below
        is asked next); else what to do instead, usually a question whose
        answer decides (the scene then leaves by itself, or stays).
        """
        return None

    def widgets(self) -> dict[str, Any]:
        """Named clickable places (`pygame.Rect` in window pixels) for scripts and tests."""
        return {}


@dataclass(frozen=True)
class Push:
    """Put `scene` on top; the current scene is paused."""

    scene: Scene


@dataclass(frozen=True)
class Pop:
    """Leave the top scene; the one below resumes with `result`."""

    result: object = None


@dataclass(frozen=True)
class Replace:
    """Swap the top scene for `scene` (the old one exits, the new one enters)."""

    scene: Scene


@dataclass(frozen=True)
class Quit:
    """Leave every scene, top first, and end the application."""


Transition = Push | Pop | Replace | Quit


class SceneStack:
    """The screens currently open, bottom to top, and the lifecycle calls between them."""

    def __init__(self, context: Any = None) -> None:
        self.context = context
        self._scenes: list[Scene] = []

    def __len__(self) -> int:
        return len(self._scenes)

    def __iter__(self) -> Iterator[Scene]:
        return iter(self._scenes)

    @property
    def top(self) -> Scene | None:
        return self._scenes[-1] if self._scenes else None

    def visible(self) -> list[Scene]:
        """Scenes to draw, bottom first: the top one and any below it up to an opaque one."""
        start = len(self._scenes) - 1
        while start > 0 and not self._scenes[start].opaque:
            start -= 1
        return self._scenes[max(start, 0) :]

    def close(self) -> None:
        """The window is being closed: leave the scenes top first, unless one would lose work.

        A scene that would (a take still recording) answers `close_requested` with
        a question and the closing stops there, the scenes above it already left;
        nothing happens while a question is open (it is answered first).
        """
        while self._scenes:
            top = self._scenes[-1]
            if top.waits_for_answer:
                return
            transition = top.close_requested()
            if transition is not None:
                self.apply(transition)
                return
            self.apply(Pop())

    def apply(self, transition: Transition | None) -> None:
        """Carry out one transition; None does nothing.

        If a new scene's `enter` raises, it is taken off again, the scene below
        resumes, and the error propagates for the app to report.
        """
        if transition is None:
            return
        if isinstance(transition, Push):
            if self.top is not None:
                self.top.pause()
            self._enter(transition.scene)
        elif isinstance(transition, Pop):
            if self._scenes:
                self._scenes.pop().exit()
            if self.top is not None:
                self.top.resume(transition.result)
        elif isinstance(transition, Replace):
            if self._scenes:
                self._scenes.pop().exit()
            self._enter(transition.scene)
        elif isinstance(transition, Quit):
            while self._scenes:
                self._scenes.pop().exit()
        else:
            raise TypeError(f"not a scene transition: {transition!r}")

    def _enter(self, scene: Scene) -> None:
        self._scenes.append(scene)
        try:
            scene.enter(self.context)
        except BaseException:
            self._scenes.pop()
            if self.top is not None:
                self.top.resume(None)
            raise
