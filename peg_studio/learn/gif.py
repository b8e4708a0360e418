"""Animated GIFs of rollouts, drawn headless through the sim's canvas protocol with Pillow.

An env's `draw(canvas)` describes a frame in world units; `ImageCanvas` is a
`Canvas` that rasterizes those calls onto a Pillow image (Pillow is a declared
dependency), so `peg-studio replay --gif` works without a display and without
pygame. Recorded frames (`RecordingCanvas`) can be replayed onto it too.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

from peg_studio.errors import PegError
from peg_studio.sim.canvas import (
    Canvas,
    DrawCall,
    Point,
    RecordingCanvas,
    WorldBounds,
    check_role,
    drawn_world,
)

if TYPE_CHECKING:
    from PIL import Image

__all__ = ["PALETTE", "GifWriter", "ImageCanvas", "SavedGif", "replay_calls"]

PALETTE: dict[str, tuple[int, int, int]] = {
    "background": (245, 245, 240),
    "free": (232, 236, 241),
    "obstacle": (52, 58, 64),
    "goal": (76, 175, 80),
    "start": (144, 202, 249),
    "agent": (229, 57, 53),
    "trail": (255, 167, 38),
    "sensor": (171, 71, 188),
    "grid": (176, 190, 197),
    "text": (33, 33, 33),
}
"""A fixed colour per drawing role (the studio's themes have their own)."""


class ImageCanvas:
    """A `Canvas` onto a new RGB Pillow image covering `bounds` = (xmin, ymin, xmax, ymax).

    World y grows downward like the screen (the grid world) unless `y_up` (an
    env's `world_y_up`, the car); the scale is `pixels_per_unit`, capped so the
    longer side is at most `max_side` pixels.
    """

    def __init__(
        self,
        bounds: WorldBounds,
        *,
        pixels_per_unit: float = 48.0,
        max_side: int = 640,
        y_up: bool = False,
    ) -> None:
        from PIL import Image, ImageDraw

        xmin, ymin, xmax, ymax = (float(v) for v in bounds)
        if not (xmax > xmin and ymax > ymin):
            raise PegError(f"world bounds {bounds} are empty; expected xmin < xmax and ymin < ymax")
        self.scale = min(pixels_per_unit, max_side / max(xmax - xmin, ymax - ymin))
        self.origin = (xmin, ymin)
        self.top = ymax
        self.y_up = y_up
        size = (
            max(1, round((xmax - xmin) * self.scale)),
            max(1, round((ymax - ymin) * self.scale)),
        )
        self.image = Image.new("RGB", size, PALETTE["background"])
        self._draw = ImageDraw.Draw(self.image)

    def _px(self, x: float, y: float) -> tuple[float, float]:
        row = (self.top - y) if self.y_up else (y - self.origin[1])
        return ((x - self.origin[0]) * self.scale, row * self.scale)

    def _fill(self, role: str, outline: bool) -> dict[str, Any]:
        colour = PALETTE[check_role(role)]
        return {"outline": colour, "width": 1} if outline else {"fill": colour}

    def rect(
        self, x: float, y: float, width: float, height: float, role: str, *, outline: bool = False
    ) -> None:
        (x0, y0), (x1, y1) = self._px(x, y), self._px(x + width, y + height)
        box = (min(x0, x1), min(y0, y1), max(x0, x1), max(y0, y1))
        self._draw.rectangle(box, **self._fill(role, outline))

    def circle(
        self, x: float, y: float, radius: float, role: str, *, outline: bool = False
    ) -> None:
        cx, cy = self._px(x, y)
        r = radius * self.scale
        self._draw.ellipse((cx - r, cy - r, cx + r, cy + r), **self._fill(role, outline))

    def polygon(self, points: Sequence[Point], role: str, *, outline: bool = False) -> None:
        if len(points) >= 2:
            self._draw.polygon([self._px(*p) for p in points], **self._fill(role, outline))

    def line(self, points: Sequence[Point], role: str, *, width: float = 0.05) -> None:
        if len(points) >= 2:
            pixels = max(1, round(width * self.scale))
            self._draw.line(
                [self._px(*p) for p in points], fill=PALETTE[check_role(role)], width=pixels
            )

    def text(self, x: float, y: float, text: str, role: str = "text", *, size: float = 0.5) -> None:
        self._draw.text(self._px(x, y), str(text), fill=PALETTE[check_role(role)])


def replay_calls(calls: Iterable[DrawCall] | RecordingCanvas, canvas: Canvas) -> None:
    """Draw recorded canvas calls (e.g. a rollout's saved frames) onto another canvas."""
    for call in calls.calls if isinstance(calls, RecordingCanvas) else calls:
        getattr(canvas, call.kind)(*call.args, call.role, **dict(call.options))


class SavedGif(NamedTuple):
    """A written GIF and the number of frames it holds."""

    path: Path
    frames: int


class GifWriter:
    """Collects frames of a rollout (`capture(env)`) and writes them as one animated GIF."""

    def __init__(self, *, fps: float = 6.0, pixels_per_unit: float = 48.0) -> None:
        if fps <= 0:
            raise PegError(f"a GIF needs a positive frame rate, got {fps}")
        self.fps = fps
        self.pixels_per_unit = pixels_per_unit
        self.frames: list[Image.Image] = []

    def capture(self, env: object) -> None:
        """Draw the env's current state as the next frame."""
        base = drawn_world(env)
        canvas = ImageCanvas(
            base.world_bounds,
            pixels_per_unit=self.pixels_per_unit,
            y_up=bool(getattr(base, "world_y_up", False)),
        )
        base.draw(canvas)
        self.frames.append(canvas.image)

    def add_recording(
        self,
        recording: RecordingCanvas,
        bounds: WorldBounds,
        *,
        y_up: bool = False,
    ) -> None:
        """Add a frame from recorded canvas calls."""
        canvas = ImageCanvas(bounds, pixels_per_unit=self.pixels_per_unit, y_up=y_up)
        replay_calls(recording, canvas)
        self.frames.append(canvas.image)

    def save(self, path: str | Path) -> SavedGif:
        """Write the GIF (looping forever); raises PegError when nothing was captured.

        Consecutive identical frames become one frame shown for their summed time
        (GIF encoders merge them anyway), so `SavedGif.frames` is the number of
        frames the file really has.
        """
        if not self.frames:
            raise PegError("no frames to write: the rollout drew nothing")
        step_ms = round(1000 / self.fps)
        frames: list[Image.Image] = []
        durations: list[int] = []
        previous: bytes | None = None
        for image in self.frames:
            pixels = image.tobytes()
            if pixels == previous:
                durations[-1] += step_ms
                continue
            frames.append(image)
            durations.append(step_ms)
            previous = pixels
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        first, *rest = frames
        first.save(
            path,
            save_all=True,
            append_images=rest,
            duration=durations if len(durations) > 1 else durations[0],
            loop=0,
            optimize=False,
        )
        return SavedGif(path, len(frames))
