"""The pygame side of the sim's `Canvas` protocol, and the camera from world units to pixels.

An env describes its state with `env.draw(canvas)` in world units; `Camera`
is the one place where world coordinates become window pixels (and back, for
clicks). `capture(env)` records a frame's draw calls once per simulation step,
`interpolate` blends the last two captures for smooth motion at the display's
rate, and `PygameCanvas.replay` draws a capture onto a Surface.
"""

from __future__ import annotations

import math
from array import array
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import pygame

from peg_studio.sim.canvas import DrawCall, Point, RecordingCanvas
from peg_studio.ui import theme


@dataclass(frozen=True)
class Camera:
    """Maps the world rectangle `bounds` into the pixel rectangle `viewport`, keeping aspect.

    `y_up=True` for worlds whose y axis points up (the screen's points down).
    """

    bounds: tuple[float, float, float, float]
    viewport: pygame.Rect
    y_up: bool = False
    margin_px: int = 8
    scale: float = field(init=False, compare=False)
    origin: tuple[float, float] = field(init=False, compare=False)

    def __post_init__(self) -> None:
        xmin, ymin, xmax, ymax = self.bounds
        width = max(self.viewport.width - 2 * self.margin_px, 1)
        height = max(self.viewport.height - 2 * self.margin_px, 1)
        scale = min(width / max(xmax - xmin, 1e-9), height / max(ymax - ymin, 1e-9))
        left = self.viewport.centerx - (xmax - xmin) * scale / 2
        top = self.viewport.centery - (ymax - ymin) * scale / 2
        object.__setattr__(self, "scale", scale)  # pixels per world unit
        object.__setattr__(self, "origin", (left, top))  # pixel of the world's top-left corner

    def to_screen(self, x: float, y: float) -> tuple[float, float]:
        xmin, ymin, _, ymax = self.bounds
        left, top = self.origin
        row = (ymax - y) if self.y_up else (y - ymin)
        return left + (x - xmin) * self.scale, top + row * self.scale

    def moved_to(self, viewport: pygame.Rect) -> Camera:
        """The same view drawn into another rectangle of the same size (an off-screen layer)."""
        return Camera(self.bounds, pygame.Rect(viewport), self.y_up, self.margin_px)

    def to_world(self, px: float, py: float) -> tuple[float, float]:
        xmin, ymin, _, ymax = self.bounds
        left, top = self.origin
        scale = self.scale
        x = xmin + (px - left) / scale
        row = (py - top) / scale
        return x, (ymax - row) if self.y_up else (ymin + row)

    def cell_at(self, px: float, py: float) -> tuple[int, int] | None:
        """The grid cell (row, col) under a pixel, for worlds whose cells are unit squares."""
        x, y = self.to_world(px, py)
        xmin, ymin, xmax, ymax = self.bounds
        if not (xmin <= x < xmax and ymin <= y < ymax):
            return None
        return math.floor(y), math.floor(x)

    def cell_center(self, row: int, col: int) -> tuple[int, int]:
        """Pixel centre of grid cell (row, col)."""
        px, py = self.to_screen(col + 0.5, row + 0.5)
        return round(px), round(py)


class CaptureCanvas(RecordingCanvas):
    """A `RecordingCanvas` that hands "trail" lines to a `TrailLayer` instead of copying them.

    A trail grows by one point per step for as long as the recording runs;
    copying it every step (and drawing it every frame) would make the cost of
    a frame grow with the recording. The layer draws only the new segments.
    """

    def __init__(self, trail: TrailLayer | None) -> None:
        super().__init__()
        self.trail = trail

    def _record(self, kind: str, role: str, args: tuple, **options: object) -> None:
        # Once per call per step: no role check here (the theme shows unknown roles magenta).
        self.calls.append(DrawCall(kind, role, args, tuple(sorted(options.items()))))

    def rect(
        self, x: float, y: float, width: float, height: float, role: str, *, outline: bool = False
    ) -> None:
        # The hot path (a grid draws every cell every step): no conversions, no sorting.
        self.calls.append(DrawCall("rect", role, (x, y, width, height), (("outline", outline),)))

    def line(self, points: Sequence[Point], role: str, *, width: float = 0.05) -> None:
        if role == "trail" and self.trail is not None:
            self.trail.update(points, width)
            self.calls.append(DrawCall("trail", "trail", ()))  # where the layer is drawn
            return
        super().line(points, role, width=width)


def capture(drawable, trail: TrailLayer | None = None) -> tuple[DrawCall, ...]:
    """Record what `drawable.draw(canvas)` asks for, once, to redraw it every frame."""
    canvas = CaptureCanvas(trail)
    drawable.draw(canvas)
    return tuple(canvas.calls)


DYNAMIC_ROLES = frozenset({"agent", "trail", "sensor"})
"""Roles that move; everything drawn before the first of them is a static background."""


def split_static(calls: Sequence[DrawCall]) -> tuple[tuple[DrawCall, ...], tuple[DrawCall, ...]]:
    """(background, moving): the leading calls before the first dynamic role, and the rest."""
    for index, call in enumerate(calls):
        if call.role in DYNAMIC_ROLES or call.kind == "trail":
            return tuple(calls[:index]), tuple(calls[index:])
    return tuple(calls), ()


class StaticLayer:
    """A world's unchanging background, with the settled part of its trail, rendered once.

    Each frame costs one opaque blit; a step adds only its new trail segment
    to the cached surface, so drawing does not slow down as the trail grows.
    An `overlay` (anything with `draw(surface, camera)`, compared by value) is
    drawn over the background and under the trail; it is re-rendered only when
    it changes.
    """

    def __init__(self) -> None:
        self._calls: tuple[DrawCall, ...] | None = None
        self._camera: Camera | None = None
        self._clean: pygame.Surface | None = None
        self._surface: pygame.Surface | None = None
        self._local: Camera | None = None
        self._trail_generation = -1
        self._trail_drawn = 0
        self._overlay: object = None

    def draw(
        self,
        surface: pygame.Surface,
        camera: Camera,
        calls: tuple[DrawCall, ...],
        trail: TrailLayer | None = None,
        overlay: Any = None,
    ) -> None:
        generation = trail.generation if trail is not None else 0
        if (
            self._clean is None
            or camera != self._camera
            or (calls is not self._calls and calls != self._calls)
            or (overlay is not self._overlay and overlay != self._overlay)
        ):
            area = camera.viewport
            self._clean = pygame.Surface(area.size)
            self._clean.fill(theme.world_colour("background"))
            self._local = camera.moved_to(pygame.Rect((0, 0), area.size))
            PygameCanvas(self._clean, self._local).replay(calls)
            if overlay is not None:
                overlay.draw(self._clean, self._local)
            self._calls, self._camera, self._overlay = calls, camera, overlay
            self._surface = None
        if (
            self._surface is None
            or generation != self._trail_generation
            or (trail is not None and trail.settled < self._trail_drawn)
        ):
            if self._surface is None:
                self._surface = self._clean.copy()
            else:  # a new trail starts on the clean background, in the same surface
                self._surface.blit(self._clean, (0, 0))
            self._trail_generation, self._trail_drawn = generation, 0
        if trail is not None:
            self._trail_drawn = trail.draw_settled(self._surface, self._local, self._trail_drawn)
        surface.blit(self._surface, camera.viewport)


class TrailLayer:
    """The points of a trail, taken incrementally: O(new points) per step.

    `update` receives the env's whole trail each step but reads only the points
    it has not seen. The settled segments are drawn once onto a `StaticLayer`;
    the newest segment is drawn per frame, interpolated, so it ends at the agent.
    The points are kept as two flat float arrays (16 bytes a point, no object
    per step): a take of hours keeps its whole trail for a redraw after a resize.
    """

    def __init__(self) -> None:
        self._xs = array("d")
        self._ys = array("d")
        self.width = 0.05
        self.generation = 0

    @property
    def points(self) -> list[Point]:
        """Every point so far, as (x, y) tuples (a new list)."""
        return list(zip(self._xs, self._ys, strict=True))

    @property
    def settled(self) -> int:
        """Points whose segments no longer move (all but the newest)."""
        return max(len(self._xs) - 1, 0)

    def clear(self) -> None:
        del self._xs[:], self._ys[:]
        self.generation += 1

    def update(self, points: Sequence[Point], width: float) -> None:
        count, known = len(points), len(self._xs)
        if count < known or (
            count and known and (float(points[0][0]), float(points[0][1])) != self._point(0)
        ):
            self.clear()
            known = 0
        self.width = width
        for index in range(known, count):
            x, y = points[index]
            self._xs.append(float(x))
            self._ys.append(float(y))

    def _point(self, index: int) -> Point:
        return self._xs[index], self._ys[index]

    def set_prefix(self, points: Sequence[Point], count: int, width: float) -> None:
        """Show the first `count` points of a known trail (scrubbing a replay back and forth)."""
        if count < len(self._xs):
            self.clear()
        self.update(points[:count], width)

    def _pixel_width(self, camera: Camera) -> int:
        return max(1, round(self.width * camera.scale))

    def draw_settled(self, target: pygame.Surface, camera: Camera, drawn: int) -> int:
        """Draw the settled segments after the first `drawn` points; return the new count."""
        settled = self.settled
        if drawn < settled:
            first = max(drawn - 1, 0)
            pixels = [
                camera.to_screen(x, y)
                for x, y in zip(self._xs[first:settled], self._ys[first:settled], strict=True)
            ]
            if len(pixels) >= 2:
                colour = theme.world_colour("trail")
                pygame.draw.lines(target, colour, False, pixels, self._pixel_width(camera))
        return max(drawn, settled)

    def draw(self, surface: pygame.Surface, camera: Camera, alpha: float = 1.0) -> None:
        """The newest segment, growing with `alpha` as the agent moves along it."""
        if len(self._xs) < 2:
            return
        (x0, y0), (x1, y1) = self._point(-2), self._point(-1)
        head = (_lerp(x0, x1, alpha), _lerp(y0, y1, alpha))
        colour = theme.world_colour("trail")
        pygame.draw.line(
            surface,
            colour,
            camera.to_screen(x0, y0),
            camera.to_screen(*head),
            self._pixel_width(camera),
        )


def _lerp(a: float, b: float, alpha: float) -> float:
    return a + (b - a) * alpha


def _lerp_points(a: tuple[Point, ...], b: tuple[Point, ...], alpha: float) -> tuple[Point, ...]:
    if len(a) == len(b):
        return tuple(
            (_lerp(p[0], q[0], alpha), _lerp(p[1], q[1], alpha)) for p, q in zip(a, b, strict=True)
        )
    if len(b) == len(a) + 1 and a:
        # a trail that grew by one point: draw its new end moving from the old end
        head = (_lerp(a[-1][0], b[-1][0], alpha), _lerp(a[-1][1], b[-1][1], alpha))
        return (*b[:-1], head)
    return b


def _lerp_call(a: DrawCall, b: DrawCall, alpha: float) -> DrawCall:
    if a.kind != b.kind or a.role != b.role or a.args == b.args:
        return b
    if b.kind in ("polygon", "line"):
        return DrawCall(b.kind, b.role, (_lerp_points(a.args[0], b.args[0], alpha),), b.options)
    if b.kind == "text":
        return b
    return DrawCall(
        b.kind,
        b.role,
        tuple(_lerp(p, q, alpha) for p, q in zip(a.args, b.args, strict=True)),
        b.options,
    )


def interpolate(
    previous: Sequence[DrawCall], current: Sequence[DrawCall], alpha: float
) -> Sequence[DrawCall]:
    """The frame `alpha` of the way from `previous` to `current`, blending coordinates.

    Calls are paired by kind and role in order (the k-th agent circle with the
    k-th agent circle), so a call that appears between the two captures (a
    trail's first segment) is simply drawn as it is.
    """
    if alpha >= 1.0 or previous is current:
        return current
    if len(previous) == len(current):
        return [_lerp_call(a, b, alpha) for a, b in zip(previous, current, strict=True)]
    earlier: dict[tuple[str, str], list[DrawCall]] = {}
    for call in previous:
        earlier.setdefault((call.kind, call.role), []).append(call)
    seen: dict[tuple[str, str], int] = {}
    blended = []
    for call in current:
        key = (call.kind, call.role)
        index = seen.get(key, 0)
        seen[key] = index + 1
        matches = earlier.get(key, ())
        blended.append(_lerp_call(matches[index], call, alpha) if index < len(matches) else call)
    return blended


class PygameCanvas:
    """The sim's `Canvas` drawn on a pygame Surface through a `Camera`, colours from the theme.

    `colour` (RGB or RGBA) replaces every role's colour and `edge_px` the width of
    outlines, for layers drawn in one style (a hard spec's band in its margin's colour).
    """

    def __init__(
        self,
        surface: pygame.Surface,
        camera: Camera,
        *,
        colour: tuple[int, ...] | None = None,
        edge_px: int | None = None,
    ) -> None:
        self.surface = surface
        self.camera = camera
        self.colour = colour
        self.edge_px = edge_px

    def _colour(self, role: str) -> tuple[int, ...]:
        return self.colour if self.colour is not None else theme.world_colour(role)

    def _edge(self, default: int) -> int:
        return self.edge_px if self.edge_px is not None else default

    def _px(self, value: float) -> int:
        return max(1, round(value * self.camera.scale))

    def rect(
        self, x: float, y: float, width: float, height: float, role: str, *, outline: bool = False
    ) -> None:
        x0, y0 = self.camera.to_screen(x, y)
        x1, y1 = self.camera.to_screen(x + width, y + height)
        left, top = round(min(x0, x1)), round(min(y0, y1))
        shape = pygame.Rect(left, top, round(max(x0, x1)) - left, round(max(y0, y1)) - top)
        pygame.draw.rect(
            self.surface, self._colour(role), shape, width=self._edge(1) if outline else 0
        )

    def circle(
        self, x: float, y: float, radius: float, role: str, *, outline: bool = False
    ) -> None:
        centre = self.camera.to_screen(x, y)
        pygame.draw.circle(
            self.surface,
            self._colour(role),
            centre,
            self._px(radius),
            width=self._edge(2) if outline else 0,
        )

    def polygon(self, points: Sequence[Point], role: str, *, outline: bool = False) -> None:
        if len(points) < 3:
            return
        pixels = [self.camera.to_screen(x, y) for x, y in points]
        pygame.draw.polygon(
            self.surface, self._colour(role), pixels, width=self._edge(2) if outline else 0
        )

    def line(self, points: Sequence[Point], role: str, *, width: float = 0.05) -> None:
        if len(points) < 2:
            return
        pixels = [self.camera.to_screen(x, y) for x, y in points]
        pygame.draw.lines(self.surface, self._colour(role), False, pixels, self._px(width))

    def text(self, x: float, y: float, text: str, role: str = "text", *, size: float = 0.5) -> None:
        pixel_size = min(max(self._px(size), 8), 96)
        rendered = theme.text_surface(text, pixel_size, theme.world_colour(role))
        position = self.camera.to_screen(x, y)
        self.surface.blit(rendered, (round(position[0]), round(position[1])))

    def replay(
        self, calls: Sequence[DrawCall], trail: TrailLayer | None = None, alpha: float = 1.0
    ) -> None:
        """Draw recorded calls (a `capture`, maybe `interpolate`d), the trail layer in its place."""
        for call in calls:
            if call.kind == "trail":
                if trail is not None:
                    trail.draw(self.surface, self.camera, alpha)
                continue
            getattr(self, call.kind)(*call.args, call.role, **dict(call.options))
