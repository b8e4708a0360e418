"""Animated GIFs of rollouts, drawn headless through the sim's canvas protocol with Pillow.

An env's `draw(canvas)` describes a frame in world units; `sim.render.ImageCanvas`
rasterizes it (the frames of `render_mode="rgb_array"` too), so `peg-studio replay --gif`
works without a display and without pygame. Recorded frames (`RecordingCanvas`) are
replayed onto it.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

from peg_studio.errors import PegError
from peg_studio.sim.canvas import Canvas, DrawCall, RecordingCanvas, WorldBounds
from peg_studio.sim.render import ImageCanvas, draw_image

if TYPE_CHECKING:
    from PIL import Image

__all__ = ["GifWriter", "SavedGif", "replay_calls"]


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
        self.frames.append(draw_image(env, pixels_per_unit=self.pixels_per_unit))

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
