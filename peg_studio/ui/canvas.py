"""The pygame side of the sim's `Canvas` protocol, and the camera from world units to pixels.

An env describes its state with `env.draw(canvas)` in world units; `Camera`
is the one place where world coordinates become window pixels (and back, for
clicks). `capture(env)` records a frame's draw calls once per simulation step,
`interpolate` blends the last two captures for smooth motion at the display's
rate, and `PygameCanvas.replay` draws a capture onto a Surface.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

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

    @property
    def scale(self) -> float:
        """Pixels per world unit."""
        xmin, ymin, xmax, ymax = self.bounds
        width = max(self.viewport.width - 2 * self.margin_px, 1)
        height = max(self.viewport.height - 2 * self.margin_px, 1)
        return min(width / max(xmax - xmin, 1e-9), height / max(ymax - ymin, 1e-9))

    @property
    def origin(self) -> tuple[float, float]:
        """Pixel position of the world corner drawn top-left (centred in the viewport)."""
        xmin, ymin, xmax, ymax = self.bounds
        scale = self.scale
        left = self.viewport.centerx - (xmax - xmin) * scale / 2
        top = self.viewport.centery - (ymax - ymin) * scale / 2
        return left, top

    def to_screen(self, x: float, y: float) -> tuple[float, float]:
        xmin, ymin, _, ymax = self.bounds
        left, top = self.origin
        scale = self.scale
        row = (ymax - y) if self.y_up else (y - ymin)
        return left + (x - xmin) * scale, top + row * scale

    def to_world(self, px: float, py: float) -> tuple[float, float]:
        xmin, ymin, _, ymax = self.bounds
        left, top = self.origin
        scale = self.scale
        x = xmin + (px - left) / scale
        row = (py - top) / scale
        return x, (ymax - row) if self.y_up else (ymin + row)

    def world_rect(self) -> pygame.Rect:
        """The pixels the whole world covers."""
        xmin, ymin, xmax, ymax = self.bounds
        left, top = self.origin
        return pygame.Rect(
            round(left),
            round(top),
            round((xmax - xmin) * self.scale),
            round((ymax - ymin) * self.scale),
        )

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


class TrailLayer:
    """A trail drawn incrementally on its own surface: O(new points) per step, one blit per frame.

    `update` receives the env's whole trail each step but reads only the points
    it has not seen (a shorter trail means a new episode and starts over). The
    newest segment is drawn per frame, interpolated, so the trail ends at the agent.
    """

    def __init__(self) -> None:
        self.points: list[Point] = []
        self.width = 0.05
        self._surface: pygame.Surface | None = None
        self._camera: Camera | None = None
        self._drawn = 0

    def clear(self) -> None:
        self.points.clear()
        self._surface = None
        self._drawn = 0

    def update(self, points: Sequence[Point], width: float) -> None:
        count = len(points)
        if count < len(self.points) or (
            count and self.points and tuple(points[0]) != self.points[0]
        ):
            self.clear()
        self.width = width
        for index in range(len(self.points), count):
            x, y = points[index]
            self.points.append((float(x), float(y)))

    def set_prefix(self, points: Sequence[Point], count: int, width: float) -> None:
        """Show the first `count` points of a known trail (scrubbing a replay back and forth)."""
        if count < len(self.points):
            self.clear()
        self.update(points[:count], width)

    def draw(self, surface: pygame.Surface, camera: Camera, alpha: float = 1.0) -> None:
        """Blit the trail; its newest segment grows with `alpha`, as the agent moves along it."""
        if len(self.points) < 2:
            return
        pixel_width = max(1, round(self.width * camera.scale))
        if (
            self._surface is None
            or self._camera != camera
            or self._surface.get_size() != surface.get_size()
        ):
            self._surface = pygame.Surface(surface.get_size(), pygame.SRCALPHA)
            self._camera = camera
            self._drawn = 0
        colour = theme.world_colour("trail")
        settled = len(self.points) - 1  # the newest segment is drawn per frame
        if self._drawn < settled:
            start = max(self._drawn - 1, 0)
            pixels = [camera.to_screen(x, y) for x, y in self.points[start:settled]]
            if len(pixels) >= 2:
                pygame.draw.lines(self._surface, colour, False, pixels, pixel_width)
            self._drawn = settled
        area = camera.viewport
        surface.blit(self._surface, area, area)
        (x0, y0), (x1, y1) = self.points[-2], self.points[-1]
        head = (_lerp(x0, x1, alpha), _lerp(y0, y1, alpha))
        pygame.draw.line(
            surface, colour, camera.to_screen(x0, y0), camera.to_screen(*head), pixel_width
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
    """The sim's `Canvas` drawn on a pygame Surface through a `Camera`, colours from the theme."""

    def __init__(self, surface: pygame.Surface, camera: Camera) -> None:
        self.surface = surface
        self.camera = camera

    def _px(self, value: float) -> int:
        return max(1, round(value * self.camera.scale))

    def rect(
        self, x: float, y: float, width: float, height: float, role: str, *, outline: bool = False
    ) -> None:
        x0, y0 = self.camera.to_screen(x, y)
        x1, y1 = self.camera.to_screen(x + width, y + height)
        left, top = round(min(x0, x1)), round(min(y0, y1))
        shape = pygame.Rect(left, top, round(max(x0, x1)) - left, round(max(y0, y1)) - top)
        pygame.draw.rect(self.surface, theme.world_colour(role), shape, width=1 if outline else 0)

    def circle(
        self, x: float, y: float, radius: float, role: str, *, outline: bool = False
    ) -> None:
        centre = self.camera.to_screen(x, y)
        pygame.draw.circle(
            self.surface,
            theme.world_colour(role),
            centre,
            self._px(radius),
            width=2 if outline else 0,
        )

    def polygon(self, points: Sequence[Point], role: str, *, outline: bool = False) -> None:
        if len(points) < 3:
            return
        pixels = [self.camera.to_screen(x, y) for x, y in points]
        pygame.draw.polygon(
            self.surface, theme.world_colour(role), pixels, width=2 if outline else 0
        )

    def line(self, points: Sequence[Point], role: str, *, width: float = 0.05) -> None:
        if len(points) < 2:
            return
        pixels = [self.camera.to_screen(x, y) for x, y in points]
        pygame.draw.lines(self.surface, theme.world_colour(role), False, pixels, self._px(width))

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
