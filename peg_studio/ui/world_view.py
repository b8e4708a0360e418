"""A world drawn in a panel: live (an env being stepped) or replayed (a recorded session).

`WorldView` captures the env's drawing once per simulation step and blends the
last two captures every frame; `DemoPlayback` re-simulates a recorded session
from its seed and actions so any step can be shown while scrubbing.
`hard_spec_bands` asks the env to draw where each hard spec of a task is broken
(a clearance band, a workspace edge) and `BandOverlay` shows them, coloured by
how close the take is to breaking each one.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pygame

from peg_studio.recording import spec_limits
from peg_studio.sim.canvas import DrawCall, RecordingCanvas, world_bounds
from peg_studio.sim.replay import resimulate
from peg_studio.ui import theme
from peg_studio.ui.canvas import (
    Camera,
    PygameCanvas,
    StaticLayer,
    TrailLayer,
    capture,
    interpolate,
    split_static,
)

if TYPE_CHECKING:
    from peg_studio.tasks import Task

TURN_MOVE_S = 0.12
"""How long one move of a turn-based world takes on screen (each step is animated)."""


class WorldView:
    """An env's drawing in a rectangle of the window, through one `Camera`."""

    def __init__(self, env: Any) -> None:
        self.env = env
        unwrapped = env.unwrapped
        self.bounds = world_bounds(unwrapped)
        self.y_up = bool(getattr(unwrapped, "world_y_up", False))
        self.trail = TrailLayer()
        self.current: Sequence[DrawCall] = capture(unwrapped, self.trail)
        self.previous = self.current
        self.camera = Camera(self.bounds, pygame.Rect(0, 0, 100, 100), self.y_up)
        self.move_progress = 1.0
        self.drawing = WorldDrawing()
        self.overlay: BandOverlay | None = None
        """Drawn over the world's background (the hard specs' bands), when set."""

    def layout(self, rect: pygame.Rect) -> None:
        self.camera = Camera(self.bounds, pygame.Rect(rect), self.y_up)

    def snapshot(self, *, continuous: bool = True) -> None:
        """Capture the env after a step (or a reset, with `continuous=False`: no blending)."""
        captured = capture(self.env.unwrapped, self.trail)
        self.previous = self.current if continuous else captured
        self.current = captured
        self.move_progress = 0.0 if continuous else 1.0

    def advance(self, elapsed: float) -> None:
        """Turn-based worlds: move the animation of the last step on by `elapsed` seconds."""
        self.move_progress = min(self.move_progress + elapsed / TURN_MOVE_S, 1.0)

    def draw(self, surface: pygame.Surface, alpha: float) -> None:
        self.drawing.draw(
            surface, self.camera, self.previous, self.current, alpha, self.trail, self.overlay
        )


class WorldDrawing:
    """Draws captures of one world: the background once (cached), the moving rest per frame."""

    def __init__(self) -> None:
        self.background = StaticLayer()

    def draw(
        self,
        surface: pygame.Surface,
        camera: Camera,
        previous: Sequence[DrawCall],
        current: Sequence[DrawCall],
        alpha: float,
        trail: TrailLayer | None = None,
        overlay: Any = None,
    ) -> None:
        static, moving = split_static(current)
        _, moving_before = split_static(previous)
        self.background.draw(surface, camera, static, trail, overlay)
        clip = surface.get_clip()
        surface.set_clip(camera.viewport)
        PygameCanvas(surface, camera).replay(
            interpolate(moving_before, moving, alpha), trail, alpha
        )
        surface.set_clip(clip)


class Margin(enum.Enum):
    """How close a take is to breaking a hard spec, as its band shows it."""

    CLEAR = "clear"
    WARNING = "warning"
    """Within one tanh scale of breaking it (0 <= robustness < scale): the spec's unit."""
    BROKEN = "broken"


BAND_STYLES: dict[Margin, tuple[theme.Colour, int, int]] = {
    Margin.CLEAR: (theme.BAD, 56, 2),
    Margin.WARNING: (theme.WARN, 90, 3),
    Margin.BROKEN: (theme.BAD, 120, 4),
}
"""(colour, fill opacity 0..255, edge width in pixels) of a band in each margin."""


def margin_of(value: float | None, scale: float) -> Margin:
    """The margin a hard spec's live robustness `value` leaves (None: nothing seen yet)."""
    if value is None or value >= scale:
        return Margin.CLEAR
    return Margin.WARNING if value >= 0 else Margin.BROKEN


@dataclass(frozen=True)
class Band:
    """Where one hard spec is broken, as the env drew it, and what that is in words."""

    spec: str
    description: str
    calls: tuple[DrawCall, ...]


def hard_spec_bands(env: Any, task: Task, params: Mapping[str, float] | None) -> tuple[Band, ...]:
    """The bands of `task`'s hard specs that `env` can draw (its `draw_limit`), in task order."""
    draw_limit = getattr(env.unwrapped, "draw_limit", None)
    if draw_limit is None:
        return ()
    bands = []
    for spec in task.specs:
        if not spec.hard:
            continue
        canvas = RecordingCanvas()
        described: list[str] = []
        for limit in spec_limits(spec.parsed, params):
            text = draw_limit(canvas, limit.signal, limit.level, keep_above=limit.keep_above)
            if text is not None and text not in described:
                described.append(text)
        if canvas.calls:
            bands.append(Band(spec.name, ", ".join(described), tuple(canvas.calls)))
    return tuple(bands)


@dataclass(frozen=True)
class BandOverlay:
    """The bands drawn translucent (their edges opaque), each in its margin's style."""

    bands: tuple[Band, ...]
    margins: tuple[Margin, ...]

    def draw(self, surface: pygame.Surface, camera: Camera) -> None:
        layer = pygame.Surface(surface.get_size(), pygame.SRCALPHA)
        styled = [
            (band, BAND_STYLES[margin])
            for band, margin in zip(self.bands, self.margins, strict=True)
        ]
        for band, (colour, opacity, edge) in styled:
            fill = PygameCanvas(layer, camera, colour=(*colour, opacity), edge_px=edge)
            fill.replay([call for call in band.calls if not _is_edge(call)])
        for band, (colour, _, edge) in styled:
            edges = PygameCanvas(layer, camera, colour=colour, edge_px=edge)
            edges.replay([call for call in band.calls if _is_edge(call)])
        surface.blit(layer, (0, 0))


def _is_edge(call: DrawCall) -> bool:
    return call.kind == "line" or bool(dict(call.options).get("outline"))


class DemoPlayback:
    """Every step of a recorded session, re-simulated from its seed and actions.

    The env is rebuilt with the configuration the session recorded; the
    re-simulated signals are compared with the recorded ones and
    `diverges_at` is the first step where they differ (None: faithful).
    """

    def __init__(self, task: Task, session: Any, *, progress: Any = None) -> None:
        config = dict(session.header["env"]["config"])
        env = task.make_env(**config)
        self.bounds = world_bounds(env)
        self.y_up = bool(getattr(env.unwrapped, "world_y_up", False))
        self.trail_points: list[tuple[float, float]] = []
        self.trail_width = 0.1
        collector = TrailLayer()
        self.frames: list[Sequence[DrawCall]] = []
        self.diverges_at: int | None = None
        names = list(session.signals)
        total = session.steps
        for index, info in enumerate(resimulate(env, session.seed, session.actions)):
            self.frames.append(capture(env.unwrapped, collector))
            if index == 0:
                continue
            if self.diverges_at is None and any(
                not np.isclose(info["signals"][name], session.signals[name][index], atol=1e-6)
                for name in names
            ):
                self.diverges_at = index
            if progress is not None and index % 200 == 0:
                progress(index, total, "re-simulating the demonstration")
        env.close()
        self.trail_points = list(collector.points)
        self.trail_width = collector.width
        self.trail = TrailLayer()
        self.drawing = WorldDrawing()

    @property
    def steps(self) -> int:
        return len(self.frames) - 1

    def draw(self, surface: pygame.Surface, camera: Camera, step: float) -> None:
        """Draw the world at fractional `step` (blending between whole steps)."""
        step = min(max(step, 0.0), float(self.steps))
        whole = int(step)
        alpha = step - whole
        if whole >= self.steps:
            whole, alpha = self.steps, 1.0
            previous = current = self.frames[whole]
        else:
            previous, current = self.frames[whole], self.frames[whole + 1]
            whole += 1
        self.trail.set_prefix(self.trail_points, whole + 1, self.trail_width)
        self.drawing.draw(surface, camera, previous, current, alpha, self.trail)

    def camera(self, rect: pygame.Rect) -> Camera:
        return Camera(self.bounds, pygame.Rect(rect), self.y_up)
