"""Gymnasium rendering for every world, through its `draw(canvas)`, without pygame.

`ImageCanvas` rasterizes the canvas protocol onto a Pillow image. `CanvasRendering`
gives a world's env gymnasium's render contract on top of it: `render_mode` fixed at
construction, `"rgb_array"` frames (what `RecordVideo`, `utils.play` and SB3's
`make_vec_env` ask for) and `"human"`, the same frames shown in a window that the
studio's layer opens on the first frame (`HUMAN_WINDOW`, loaded by name, so the core
never imports pygame). An env adopts it by inheriting it before `gymnasium.Env`,
declaring `metadata = render_metadata(fps)`, calling `self.set_render_mode(render_mode)`
in `__init__` and `self.show_frame()` at the end of `reset` and `step`.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, ClassVar, Protocol

import numpy as np

from peg_studio.errors import PegError, RenderModeError
from peg_studio.sim.canvas import Point, WorldBounds, check_role, drawn_world

if TYPE_CHECKING:
    from numpy.typing import NDArray
    from PIL import Image

__all__ = [
    "HUMAN_WINDOW",
    "PALETTE",
    "RENDER_MODES",
    "CanvasRendering",
    "FrameWindow",
    "ImageCanvas",
    "draw_image",
    "driving_keys_to_action",
    "render_frame",
    "render_metadata",
]

RENDER_MODES = ("rgb_array", "human")
"""The render modes every world offers."""

HUMAN_WINDOW = "peg_studio.ui.frame_window:FrameWindow"
"""The window class of `render_mode="human"`, imported on its first frame."""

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
    "limit": (239, 154, 154),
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


def draw_image(env: object, *, pixels_per_unit: float = 48.0) -> Image.Image:
    """The current state of `env`'s world (its wrappers looked through) as a Pillow image."""
    world = drawn_world(env)
    canvas = ImageCanvas(
        world.world_bounds,
        pixels_per_unit=pixels_per_unit,
        y_up=bool(getattr(world, "world_y_up", False)),
    )
    world.draw(canvas)
    return canvas.image


def render_frame(env: object) -> NDArray[np.uint8]:
    """`env`'s world as gymnasium's `rgb_array`: (height, width, 3) uint8, both sides even.

    Even sides because video encoders (H.264 in yuv420p, as `RecordVideo` writes) refuse
    odd ones; the last row or column is repeated when needed.
    """
    frame = np.asarray(draw_image(env), dtype=np.uint8)
    height, width = frame.shape[:2]
    padded: NDArray[np.uint8] = np.pad(frame, ((0, height % 2), (0, width % 2), (0, 0)), "edge")
    return padded


def driving_keys_to_action(
    action_from_controls: Callable[[float, float, float], NDArray[np.float32]],
) -> dict[str, NDArray[np.float32]]:
    """A driving world's keys for `gymnasium.utils.play`: W throttle, S brake, A and D steer
    (alone or with a pedal), each the action `action_from_controls(steering, throttle, brake)`."""
    pedals = {"": (0.0, 0.0), "w": (1.0, 0.0), "s": (0.0, 1.0)}
    wheel = {"": 0.0, "a": -1.0, "d": 1.0}
    return {
        pedal_key + wheel_key: action_from_controls(steering, throttle, brake)
        for pedal_key, (throttle, brake) in pedals.items()
        for wheel_key, steering in wheel.items()
        if pedal_key + wheel_key
    }


def render_metadata(fps: int) -> dict[str, Any]:
    """A world env's gymnasium `metadata`: the modes of `RENDER_MODES` at `fps` frames a second
    (an int: `gymnasium.utils.play` refuses another type)."""
    return {"render_modes": list(RENDER_MODES), "render_fps": fps}


class FrameWindow(Protocol):
    """What `render_mode="human"` needs of its window."""

    def show(self, frame: NDArray[np.uint8], fps: float) -> None:
        """Show one `render_frame` and wait out the rest of its 1/`fps` seconds."""

    def close(self) -> None: ...


class CanvasRendering:
    """Gymnasium's render contract for an env that draws itself (see the module doc)."""

    metadata: ClassVar[dict[str, Any]]
    render_mode: str | None
    _window: FrameWindow | None = None

    def set_render_mode(self, render_mode: str | None) -> None:
        """Fix the render mode for the env's life; an unknown mode is a `RenderModeError`.

        A `TypeError` as well, so that SB3's `make_vec_env`, which asks for "rgb_array"
        first, would fall back to no rendering, as it does for an env without the keyword.
        """
        modes = self.metadata["render_modes"]
        if render_mode is not None and render_mode not in modes:
            raise RenderModeError(
                f"{type(self).__name__} has no render mode {render_mode!r}; "
                f"valid modes: {', '.join(modes)} (or None)"
            )
        self.render_mode = render_mode

    def render(self) -> NDArray[np.uint8] | None:
        """The frame ("rgb_array"), or None after showing it ("human") or without a mode."""
        if self.render_mode is None:
            return None
        frame = render_frame(self)
        if self.render_mode == "rgb_array":
            return frame
        if self._window is None:
            module, name = HUMAN_WINDOW.split(":")
            self._window = getattr(importlib.import_module(module), name)()
        self._window.show(frame, float(self.metadata["render_fps"]))
        return None

    def show_frame(self) -> None:
        """In "human" mode, render: gymnasium's human mode draws after every reset and step."""
        if self.render_mode == "human":
            self.render()

    def close(self) -> None:
        """Close the human-mode window, if one was opened."""
        if self._window is not None:
            self._window.close()
            self._window = None
