"""The window of gymnasium's `render_mode="human"`: an env's frames shown as they come.

`peg_studio.sim.render.CanvasRendering` opens one on the first human-mode frame (by
name, so the core never imports pygame); it shows the same picture as "rgb_array".
"""

from __future__ import annotations

import numpy as np
import pygame
from numpy.typing import NDArray

__all__ = ["FrameWindow"]


class FrameWindow:
    """A pygame window sized to the first frame; closing it only stops the showing."""

    def __init__(self, caption: str = "PeG Studio") -> None:
        self.caption = caption
        self.screen: pygame.Surface | None = None
        self.clock = pygame.time.Clock()

    def show(self, frame: NDArray[np.uint8], fps: float) -> None:
        """Draw `frame` ((height, width, 3) uint8), keep the window responsive, hold 1/fps s."""
        if self.screen is None:
            pygame.display.init()
            pygame.display.set_caption(self.caption)
            self.screen = pygame.display.set_mode((frame.shape[1], frame.shape[0]))
        pygame.event.pump()
        pygame.surfarray.blit_array(self.screen, np.ascontiguousarray(frame.swapaxes(0, 1)))
        pygame.display.flip()
        self.clock.tick(fps)

    def close(self) -> None:
        if self.screen is not None:
            pygame.display.quit()
            self.screen = None
